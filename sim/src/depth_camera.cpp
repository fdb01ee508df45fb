#include "ferroclimb/sim/depth_camera.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <random>
#include <thread>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/core/yaml_reader.h"

namespace ferroclimb {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

double deg2rad(double deg) { return deg * kPi / 180.0; }

/// splitmix64: decorrelates the seeds of neighbouring rows.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

/// What the ray of one pixel hit, before any sensor error.
struct PixelHit {
  float true_depth_m = kNaN;  ///< NaN: nothing within range
  float cos_incidence = 1.0f;
  float roughness_m = 0.0f;
  int face_id = -1;
};

/// Runs body(row) for every row, rows interleaved over `threads` threads. Each row's random stream
/// depends only on the row, so the split does not change the result.
template <typename Body>
void forEachRow(int height, int threads, const Body& body) {
  threads = std::clamp(threads, 1, std::max(1, height));
  if (threads == 1) {
    for (int v = 0; v < height; ++v) body(v);
    return;
  }
  std::vector<std::thread> workers;
  std::exception_ptr error;
  std::mutex error_mutex;
  workers.reserve(threads);
  for (int k = 0; k < threads; ++k) {
    workers.emplace_back([&, k] {
      try {
        for (int v = k; v < height; v += threads) body(v);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
      }
    });
  }
  for (auto& w : workers) w.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace

DepthCameraConfig DepthCameraConfig::load(const std::string& path) {
  const YamlObject root = YamlObject::loadFile(path);
  DepthCameraConfig c;
  if (root.getInt("format") != 1)
    root.fail("format", "unsupported format (this program reads format 1)");
  c.name = root.getString("name");
  c.width = root.getInt("width");
  if (c.width <= 0) root.fail("width", "must be > 0");
  c.height = root.getInt("height");
  if (c.height <= 0) root.fail("height", "must be > 0");
  c.hfov_deg = root.getPositive("hfov_deg");
  if (c.hfov_deg >= 180) root.fail("hfov_deg", "must be below 180");
  c.vfov_deg = root.getPositive("vfov_deg");
  if (c.vfov_deg >= 180) root.fail("vfov_deg", "must be below 180");
  c.min_range_m = root.getPositive("min_range_m", true);
  c.max_range_m = root.getPositive("max_range_m");
  if (c.max_range_m <= c.min_range_m) root.fail("max_range_m", "must be larger than min_range_m");
  c.depth_scale = root.getPositive("depth_scale");
  c.frame_rate_hz = root.getPositive("frame_rate_hz");

  const YamlObject stereo = root.getObject("stereo");
  c.baseline_m = stereo.getPositive("baseline_m");
  c.disparity_sigma_px = stereo.getPositive("disparity_sigma_px", true);
  c.quantise = stereo.getBool("quantise");
  stereo.finish();

  const YamlObject dropouts = root.getObject("dropouts");
  c.edge_relative_threshold = dropouts.getPositive("edge_relative_threshold");
  c.edge_probability = dropouts.getPositive("edge_probability", true);
  if (c.edge_probability > 1) dropouts.fail("edge_probability", "must be a probability (0..1)");
  c.grazing_start_deg = dropouts.getPositive("grazing_start_deg", true);
  c.grazing_full_deg = dropouts.getPositive("grazing_full_deg", true);
  if (c.grazing_full_deg > 90) dropouts.fail("grazing_full_deg", "must be at most 90");
  if (c.grazing_full_deg < c.grazing_start_deg) {
    dropouts.fail("grazing_full_deg", "must be at least grazing_start_deg");
  }
  dropouts.finish();

  if (root.has("roughness_m")) {
    const YamlObject roughness = root.getObject("roughness_m");
    for (const std::string& key : roughness.keys()) {
      const auto condition = conditionFromString(key);
      if (!condition)
        roughness.fail(key, "unknown condition (expected rust|paint|dirt|crack|weld_seam)");
      c.roughness_m[*condition] = roughness.getPositive(key, true);
    }
    roughness.finish();
  } else {
    root.getString("roughness_m", "");
  }
  root.finish();
  return c;
}

DepthCameraConfig DepthCameraConfig::noiseFree() const {
  DepthCameraConfig c = *this;
  c.disparity_sigma_px = 0.0;
  c.quantise = false;
  c.edge_probability = 0.0;
  c.grazing_start_deg = 90.0;
  c.grazing_full_deg = 90.0;
  c.roughness_m.clear();
  return c;
}

DepthCamera::DepthCamera(const DepthCameraConfig& config) : config_(config) {
  info_.width = config.width;
  info_.height = config.height;
  info_.fx = 0.5 * config.width / std::tan(0.5 * deg2rad(config.hfov_deg));
  info_.fy = 0.5 * config.height / std::tan(0.5 * deg2rad(config.vfov_deg));
  // Pixel centres sit at integer coordinates, so the image spans -0.5 .. width-0.5 and its centre
  // is (width-1)/2.
  info_.cx = 0.5 * (config.width - 1);
  info_.cy = 0.5 * (config.height - 1);
  info_.depth_scale = config.depth_scale;
  info_.min_range_m = config.min_range_m;
  info_.max_range_m = config.max_range_m;
  info_.intrinsics_source = "file";
}

double DepthCamera::depthSigma_m(double z_m) const {
  return z_m * z_m * config_.disparity_sigma_px / (info_.fx * config_.baseline_m);
}

DepthImage DepthCamera::render(const SceneMesh& mesh, const Eigen::Isometry3d& T_world_camera,
                               std::uint64_t seed, int threads) const {
  const int width = config_.width, height = config_.height;
  const size_t n = static_cast<size_t>(width) * height;
  const Eigen::Matrix3d R_world_camera = T_world_camera.rotation();
  const Eigen::Vector3d origin_world = T_world_camera.translation();

  // Pass 1: geometry. One ray per pixel centre; depth limits apply to z, so the ray is allowed
  // max_range·|d|.
  std::vector<PixelHit> hits(n);
  forEachRow(height, threads, [&](int v) {
    for (int u = 0; u < width; ++u) {
      const Eigen::Vector3d d_camera((u - info_.cx) / info_.fx, (v - info_.cy) / info_.fy, 1.0);
      const double ray_scale = d_camera.norm();  // ray length per metre of depth
      const Eigen::Vector3d d_world = R_world_camera * (d_camera / ray_scale);
      const auto hit = mesh.castRay(origin_world, d_world, config_.max_range_m * ray_scale);
      if (!hit) continue;
      const double z = hit->distance_m / ray_scale;
      if (z < config_.min_range_m || z > config_.max_range_m) continue;
      PixelHit& out = hits[static_cast<size_t>(v) * width + u];
      out.true_depth_m = static_cast<float>(z);
      out.cos_incidence = static_cast<float>(std::abs(d_world.dot(hit->surface.normal_world)));
      out.face_id = mesh.faceId(hit->surface.solid, hit->surface.face);
      if (hit->surface.condition) {
        const auto r = config_.roughness_m.find(*hit->surface.condition);
        if (r != config_.roughness_m.end()) out.roughness_m = static_cast<float>(r->second);
      }
    }
  });

  // Pass 2: sensor errors, needing the neighbours' depths for the discontinuity test.
  DepthImage image;
  image.width = width;
  image.height = height;
  image.cloud_camera =
      pcl::PointCloud<pcl::PointXYZ>(width, height, pcl::PointXYZ(kNaN, kNaN, kNaN));
  image.cloud_camera.is_dense = false;
  image.face_ids.assign(n, -1);
  image.true_depth_m.resize(n);
  for (size_t i = 0; i < n; ++i) image.true_depth_m[i] = hits[i].true_depth_m;

  const double fB = info_.fx * config_.baseline_m;
  const double grazing_start = deg2rad(config_.grazing_start_deg);
  const double grazing_span = deg2rad(config_.grazing_full_deg) - grazing_start;
  const double edge_threshold = config_.edge_relative_threshold;
  forEachRow(height, threads, [&](int v) {
    std::mt19937_64 rng(mix(seed ^ mix(static_cast<std::uint64_t>(v) + 0x5eedull)));
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    std::normal_distribution<double> normal(0.0, 1.0);
    for (int u = 0; u < width; ++u) {
      const size_t i = static_cast<size_t>(v) * width + u;
      const PixelHit& hit = hits[i];
      if (!std::isfinite(hit.true_depth_m)) continue;
      // Every pixel with a hit draws the same four numbers, so one pixel's outcome never shifts
      // another's draws.
      const double draw_grazing = uniform(rng);
      const double draw_edge = uniform(rng);
      const double draw_disparity = normal(rng);
      const double draw_roughness = normal(rng);

      const double incidence = std::acos(std::clamp(double(hit.cos_incidence), 0.0, 1.0));
      const double p_grazing =
          grazing_span > 0 ? std::clamp((incidence - grazing_start) / grazing_span, 0.0, 1.0)
                           : (incidence >= grazing_start ? 1.0 : 0.0);
      if (draw_grazing < p_grazing) continue;

      const double z_true = hit.true_depth_m;
      if (config_.edge_probability > 0) {
        bool edge = false;
        const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
        for (int k = 0; k < 4 && !edge; ++k) {
          const int uu = u + du[k], vv = v + dv[k];
          if (uu < 0 || vv < 0 || uu >= width || vv >= height) continue;
          const float z_neighbour = hits[static_cast<size_t>(vv) * width + uu].true_depth_m;
          edge = !std::isfinite(z_neighbour) ||
                 std::abs(z_neighbour - z_true) > edge_threshold * z_true;
        }
        if (edge && draw_edge < config_.edge_probability) continue;
      }

      const Eigen::Vector3d d_camera((u - info_.cx) / info_.fx, (v - info_.cy) / info_.fy, 1.0);
      double z = z_true;
      if (hit.roughness_m > 0) {
        // A bump of height h along the normal moves the hit by h / cos(incidence) along the ray;
        // the cap keeps a grazing ray from turning millimetres into metres.
        const double along_ray =
            draw_roughness * hit.roughness_m / std::max(0.2, double(hit.cos_incidence));
        z += along_ray / d_camera.norm();
      }
      if (config_.disparity_sigma_px > 0) {
        // Stereo measures disparity d = f·B/Z; its subpixel error is what makes depth noise grow
        // with Z².
        const double disparity = fB / z + config_.disparity_sigma_px * draw_disparity;
        if (disparity <= 0) continue;
        z = fB / disparity;
      }
      if (config_.quantise) z = std::round(z / config_.depth_scale) * config_.depth_scale;
      if (z < config_.min_range_m || z > config_.max_range_m || z <= 0) continue;
      pcl::PointXYZ& p = image.cloud_camera.at(u, v);
      p.x = static_cast<float>(d_camera.x() * z);
      p.y = static_cast<float>(d_camera.y() * z);
      p.z = static_cast<float>(z);
      image.face_ids[i] = hit.face_id;
    }
  });
  return image;
}

}  // namespace ferroclimb
