// Reading single depth files (.pcd, .ply, 16-bit .png) and the pinhole helpers around them.
//
// PCD files are read into memory and their header is checked here before PCL parses the body: PCL's
// binary reader trusts the sizes in the file (a flipped bit in a compressed block's length makes it
// read past the buffer), so every size is checked against the bytes actually present first.

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "ferroclimb/core/errors.h"
#include "ferroclimb/datasets/sequence.h"
#include "sequence_internal.h"

namespace ferroclimb {
namespace {

namespace fs = std::filesystem;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

/// PCL prints its own errors to stderr; ours name the file, so its output is silenced while it
/// reads.
class QuietPcl {
 public:
  QuietPcl() : previous_(pcl::console::getVerbosityLevel()) {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  }
  ~QuietPcl() { pcl::console::setVerbosityLevel(previous_); }

 private:
  pcl::console::VERBOSITY_LEVEL previous_;
};

std::vector<unsigned char> readWholeFile(const std::string& path) {
  requireRegularFile(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open file");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw InputError(path + ": cannot read file");
  in.seekg(0, std::ios::beg);
  std::vector<unsigned char> bytes(static_cast<size_t>(size));
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size)) {
    throw InputError(path + ": cannot read file");
  }
  return bytes;
}

/// The few header values needed to bound what PCL will allocate and read.
struct PcdHeader {
  uint64_t width = 0, height = 0, points = 0, point_step = 0;
  std::string data;
  size_t data_offset = 0;  ///< first byte after the DATA line
};

PcdHeader parsePcdHeader(const std::string& path, const std::vector<unsigned char>& bytes) {
  PcdHeader header;
  std::vector<uint64_t> sizes, counts;
  bool have_width = false, have_height = false, have_points = false;
  size_t pos = 0;
  auto fail = [&](const std::string& what) -> void {
    throw InputError(path + ": not a valid PCD file: " + what);
  };
  auto parseCount = [&](const std::string& word, const std::string& key) {
    if (word.empty() || word.size() > 12 ||
        !std::all_of(word.begin(), word.end(), [](char c) { return c >= '0' && c <= '9'; })) {
      fail(key + " must be a non-negative integer, got '" + word + "'");
    }
    return static_cast<uint64_t>(std::stoull(word));
  };
  // The header is short ASCII; a DATA line must come within the first 64 KiB.
  const size_t limit = std::min<size_t>(bytes.size(), 65536);
  while (pos < limit) {
    size_t end = pos;
    while (end < bytes.size() && bytes[end] != '\n') ++end;
    if (end >= bytes.size()) fail("the header ends without a DATA line");
    std::string line(reinterpret_cast<const char*>(bytes.data()) + pos, end - pos);
    pos = end + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string key;
    words >> key;
    std::vector<std::string> values;
    for (std::string w; words >> w;) values.push_back(w);
    if (key == "SIZE" || key == "COUNT") {
      auto& out = key == "SIZE" ? sizes : counts;
      for (const auto& v : values) out.push_back(parseCount(v, key));
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      if (values.size() != 1) fail(key + " must have one value");
      const uint64_t value = parseCount(values[0], key);
      if (key == "WIDTH") header.width = value, have_width = true;
      if (key == "HEIGHT") header.height = value, have_height = true;
      if (key == "POINTS") header.points = value, have_points = true;
    } else if (key == "DATA") {
      if (values.size() != 1) fail("DATA must name one encoding");
      header.data = values[0];
      header.data_offset = pos;
      break;
    }
  }
  if (header.data.empty()) fail("no DATA line in the header");
  if (header.data != "ascii" && header.data != "binary" && header.data != "binary_compressed") {
    fail("unknown DATA encoding '" + header.data + "'");
  }
  if (!have_width) fail("no WIDTH");
  if (!have_height) header.height = 1;
  if (sizes.empty()) fail("no SIZE");
  if (!counts.empty() && counts.size() != sizes.size())
    fail("SIZE and COUNT have different lengths");
  for (size_t i = 0; i < sizes.size(); ++i) {
    const uint64_t size = sizes[i];
    if (size != 1 && size != 2 && size != 4 && size != 8) fail("SIZE values must be 1, 2, 4 or 8");
    const uint64_t count = counts.empty() ? 1 : counts[i];
    if (count == 0 || count > (1u << 16)) fail("COUNT values must be between 1 and 65536");
    header.point_step += size * count;
  }
  if (header.width == 0 || header.height == 0) fail("it has no points (WIDTH or HEIGHT is 0)");
  if (header.width > (uint64_t{1} << 32) || header.height > (uint64_t{1} << 32) ||
      header.width * header.height > (uint64_t{1} << 32) || header.point_step > (1u << 16)) {
    fail("WIDTH × HEIGHT or the point size is implausibly large");
  }
  if (have_points && header.points != header.width * header.height) {
    fail("POINTS (" + std::to_string(header.points) + ") is not WIDTH × HEIGHT (" +
         std::to_string(header.width * header.height) + ")");
  }
  header.points = header.width * header.height;
  const uint64_t body_bytes = bytes.size() - header.data_offset;
  const uint64_t need = header.points * header.point_step;
  if (header.data == "binary" && need > body_bytes) {
    fail("truncated: the header announces " + std::to_string(need) +
         " bytes of points, the file holds " + std::to_string(body_bytes));
  }
  if (header.data == "binary_compressed") {
    if (body_bytes < 8) fail("truncated: no compressed block");
    uint32_t compressed = 0, uncompressed = 0;
    std::memcpy(&compressed, bytes.data() + header.data_offset, 4);
    std::memcpy(&uncompressed, bytes.data() + header.data_offset + 4, 4);
    if (uint64_t{compressed} + 8 > body_bytes) {
      fail("truncated: the compressed block is " + std::to_string(compressed) +
           " bytes, the file holds " + std::to_string(body_bytes - 8));
    }
    // LZF packs at most about 90:1, so a block that claims more is corrupt (and would make PCL
    // allocate it).
    if (uint64_t{uncompressed} != need || need > 100 * uint64_t{compressed} + 1024) {
      fail("the compressed block unpacks to " + std::to_string(uncompressed) +
           " bytes, not WIDTH × HEIGHT × " + std::to_string(header.point_step) + " = " +
           std::to_string(need));
    }
  }
  if (header.data == "ascii" && header.points > body_bytes) {
    fail("truncated: fewer bytes than points");
  }
  return header;
}

/// x, y, z of any point type with float x, y, z fields; a point with any non-finite coordinate
/// becomes NaN.
Cloud::Ptr xyzOf(const pcl::PCLPointCloud2& blob, const std::string& path) {
  int offsets[3] = {-1, -1, -1};
  const char* names[3] = {"x", "y", "z"};
  for (const auto& field : blob.fields) {
    for (int k = 0; k < 3; ++k) {
      if (field.name == names[k]) {
        if (field.datatype != pcl::PCLPointField::FLOAT32 || field.count != 1) {
          throw InputError(path + ": field '" + field.name + "' must be one 4-byte float");
        }
        offsets[k] = static_cast<int>(field.offset);
      }
    }
  }
  for (int k = 0; k < 3; ++k) {
    if (offsets[k] < 0) throw InputError(path + ": has no '" + names[k] + "' field");
    if (static_cast<uint64_t>(offsets[k]) + 4 > blob.point_step) {
      throw InputError(path + ": field '" + std::string(names[k]) + "' lies outside the point");
    }
  }
  const uint64_t n = uint64_t{blob.width} * blob.height;
  if (n == 0) throw InputError(path + ": has no points");
  if (uint64_t{blob.row_step} * blob.height != blob.data.size() ||
      uint64_t{blob.point_step} * blob.width != blob.row_step) {
    throw InputError(path + ": point data size does not match WIDTH × HEIGHT");
  }
  auto cloud = std::make_shared<Cloud>();
  cloud->width = blob.width;
  cloud->height = blob.height;
  cloud->points.resize(n);
  bool dense = true;
  for (uint64_t i = 0; i < n; ++i) {
    const unsigned char* p = blob.data.data() + i * blob.point_step;
    float xyz[3];
    for (int k = 0; k < 3; ++k) std::memcpy(&xyz[k], p + offsets[k], 4);
    pcl::PointXYZ& out = (*cloud)[i];
    if (std::isfinite(xyz[0]) && std::isfinite(xyz[1]) && std::isfinite(xyz[2])) {
      out.x = xyz[0], out.y = xyz[1], out.z = xyz[2];
    } else {
      out.x = out.y = out.z = kNaN;
      dense = false;
    }
  }
  cloud->is_dense = dense;
  return cloud;
}

Cloud::Ptr readPcd(const std::string& path) {
  const std::vector<unsigned char> bytes = readWholeFile(path);
  const PcdHeader header = parsePcdHeader(path, bytes);
  QuietPcl quiet;
  pcl::PCDReader reader;
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0, data_type = 0;
  unsigned int data_idx = 0;
  // PCL reads the header from a stream over our copy, so it never sees more bytes than the file
  // has.
  std::istringstream stream(std::string(bytes.begin(), bytes.end()), std::ios::binary);
  try {
    if (reader.readHeader(stream, blob, origin, orientation, version, data_type, data_idx) < 0) {
      throw InputError(path + ": not a valid PCD file: PCL rejects its header");
    }
    if (blob.data.size() != header.points * header.point_step) {
      throw InputError(path + ": not a valid PCD file: inconsistent header");
    }
    int status = 0;
    if (data_type == 0) {
      stream.seekg(data_idx);
      status = reader.readBodyASCII(stream, blob, version);
    } else {
      if (data_idx != header.data_offset) {
        throw InputError(path + ": not a valid PCD file: inconsistent header");
      }
      status = reader.readBodyBinary(bytes.data(), blob, version, data_type == 2, data_idx);
    }
    if (status < 0) throw InputError(path + ": corrupt PCD point data (PCL cannot decode it)");
  } catch (const pcl::PCLException& e) {
    throw InputError(path + ": corrupt PCD file: " + e.detailedMessage());
  } catch (const std::bad_alloc&) {
    throw InputError(path + ": corrupt PCD file: its header asks for more memory than there is");
  } catch (const std::length_error&) {
    throw InputError(path + ": corrupt PCD file: inconsistent sizes");
  }
  return xyzOf(blob, path);
}

Cloud::Ptr readPly(const std::string& path) {
  const std::vector<unsigned char> bytes = readWholeFile(path);
  if (bytes.size() < 4 || std::memcmp(bytes.data(), "ply", 3) != 0 ||
      (bytes[3] != '\n' && bytes[3] != '\r')) {
    throw InputError(path + ": not a PLY file (no 'ply' magic line)");
  }
  QuietPcl quiet;
  pcl::PLYReader reader;
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0;
  try {
    if (reader.read(path, blob, origin, orientation, version) < 0) {
      throw InputError(path + ": corrupt or truncated PLY file");
    }
  } catch (const pcl::PCLException& e) {
    throw InputError(path + ": corrupt PLY file: " + e.detailedMessage());
  } catch (const std::bad_alloc&) {
    throw InputError(path + ": corrupt PLY file: its header asks for more memory than there is");
  } catch (const std::length_error&) {
    throw InputError(path + ": corrupt PLY file: inconsistent sizes");
  }
  return xyzOf(blob, path);
}

}  // namespace

std::string lowerExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext;
}

void requireRegularFile(const std::string& path) {
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (ec || !fs::exists(status)) throw InputError(path + ": no such file");
  if (fs::is_directory(status)) throw InputError(path + ": is a folder, expected a file");
  if (!fs::is_regular_file(status)) throw InputError(path + ": not a regular file");
}

Cloud::Ptr readCloudFile(const std::string& path) {
  const std::string ext = lowerExtension(path);
  if (ext == ".pcd") return readPcd(path);
  if (ext == ".ply") return readPly(path);
  throw InputError(path + ": unknown extension '" + ext + "' for a cloud (expected .pcd or .ply)");
}

namespace {

uint32_t crc32(const unsigned char* data, size_t size) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t n = 0; n < 256; ++n) {
      uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  uint32_t c = 0xffffffffu;
  for (size_t i = 0; i < size; ++i) c = table[(c ^ data[i]) & 0xff] ^ (c >> 8);
  return c ^ 0xffffffffu;
}

uint32_t bigEndian32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

/// Walks the PNG's chunks (lengths, CRCs, IHDR first, IEND last) and checks that it is 16-bit
/// greyscale, before libpng sees it: libpng prints every error on stderr, and a file that passes
/// here decodes cleanly.
void checkDepthPngStructure(const std::string& path, const std::vector<unsigned char>& bytes) {
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto fail = [&](const std::string& what) { throw InputError(path + ": corrupt PNG: " + what); };
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kSignature, 8) != 0) {
    throw InputError(path + ": not a PNG file (no PNG signature)");
  }
  size_t pos = 8;
  bool seen_header = false, seen_data = false, seen_end = false;
  while (pos < bytes.size() && !seen_end) {
    if (bytes.size() - pos < 12) fail("truncated");
    const uint32_t length = bigEndian32(&bytes[pos]);
    if (length > bytes.size() - pos - 12) fail("truncated (a chunk runs past the end of the file)");
    const std::string type(reinterpret_cast<const char*>(&bytes[pos + 4]), 4);
    const unsigned char* data = &bytes[pos + 8];
    if (crc32(&bytes[pos + 4], length + 4) != bigEndian32(data + length))
      fail("checksum error in a chunk");
    if (!seen_header) {
      if (type != "IHDR" || length != 13) fail("the first chunk is not the image header");
      const uint32_t width = bigEndian32(data), height = bigEndian32(data + 4);
      if (width == 0 || height == 0 || width > 65536 || height > 65536)
        fail("image size out of range");
      const int bit_depth = data[8], colour_type = data[9];
      if (bit_depth != 16 || colour_type != 0) {
        const char* kinds[] = {"grey", "?", "colour", "palette", "grey+alpha", "?", "colour+alpha"};
        const std::string kind = colour_type <= 6 ? kinds[colour_type] : "unknown colour type";
        throw InputError(path + ": not a 16-bit single-channel depth PNG (it is " +
                         std::to_string(bit_depth) + "-bit " + kind + ")");
      }
      seen_header = true;
    }
    seen_data |= type == "IDAT";
    seen_end = type == "IEND";
    pos += 12 + size_t{length};
  }
  if (!seen_data) fail("no image data");
  if (!seen_end) fail("truncated (no end chunk)");
}

}  // namespace

cv::Mat readDepthImage(const std::string& path) {
  const std::vector<unsigned char> bytes = readWholeFile(path);
  checkDepthPngStructure(path, bytes);
  cv::Mat image;
  {
    // OpenCV logs its own warnings for unreadable images; the InputError below says what matters.
    const auto previous = cv::utils::logging::getLogLevel();
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    try {
      image = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception& e) {
      cv::utils::logging::setLogLevel(previous);
      throw InputError(path + ": corrupt image: " + e.msg);
    }
    cv::utils::logging::setLogLevel(previous);
  }
  if (image.empty()) throw InputError(path + ": corrupt PNG (the image data does not decode)");
  if (image.depth() != CV_16U || image.channels() != 1) {
    throw InputError(path + ": not a 16-bit single-channel depth PNG");
  }
  return image;
}

Cloud::Ptr readDepthPng(const std::string& path, const CameraInfo& camera) {
  if (lowerExtension(path) != ".png") throw InputError(path + ": expected a .png depth image");
  if (!camera.hasIntrinsics()) {
    throw InputError(path + ": a depth PNG needs intrinsics (fx, fy, cx, cy, depth_scale)");
  }
  const cv::Mat image = readDepthImage(path);
  if ((camera.width > 0 && image.cols != camera.width) ||
      (camera.height > 0 && image.rows != camera.height)) {
    throw InputError(path + ": image is " + std::to_string(image.cols) + "×" +
                     std::to_string(image.rows) + " but the intrinsics say " +
                     std::to_string(camera.width) + "×" + std::to_string(camera.height));
  }
  auto cloud = std::make_shared<Cloud>(image.cols, image.rows);
  cloud->is_dense = false;
  for (int v = 0; v < image.rows; ++v) {
    const uint16_t* row = image.ptr<uint16_t>(v);
    for (int u = 0; u < image.cols; ++u) {
      pcl::PointXYZ& p = cloud->at(u, v);
      if (row[u] == 0) {
        p.x = p.y = p.z = kNaN;
        continue;
      }
      const double z = row[u] * camera.depth_scale;
      p.x = static_cast<float>((u - camera.cx) * z / camera.fx);
      p.y = static_cast<float>((v - camera.cy) * z / camera.fy);
      p.z = static_cast<float>(z);
    }
  }
  return cloud;
}

std::optional<CameraInfo> fitIntrinsics(const Cloud& cloud_camera) {
  if (cloud_camera.height <= 1) return std::nullopt;
  // Two independent 1-D regressions: u against x/z and v against y/z.
  double su = 0, sa = 0, saa = 0, sau = 0, suu = 0;
  double sv = 0, sb = 0, sbb = 0, sbv = 0, svv = 0;
  double n = 0;
  const int w = static_cast<int>(cloud_camera.width), h = static_cast<int>(cloud_camera.height);
  for (int v = 0; v < h; v += 2) {
    for (int u = 0; u < w; u += 2) {
      const pcl::PointXYZ& p = cloud_camera.at(u, v);
      if (!std::isfinite(p.z) || p.z <= 1e-6f) continue;
      const double a = p.x / p.z, b = p.y / p.z;
      su += u, sa += a, saa += a * a, sau += a * u, suu += double(u) * u;
      sv += v, sb += b, sbb += b * b, sbv += b * v, svv += double(v) * v;
      n += 1;
    }
  }
  if (n < 100) return std::nullopt;
  const double var_a = saa - sa * sa / n, var_b = sbb - sb * sb / n;
  if (var_a <= 1e-12 * n || var_b <= 1e-12 * n) return std::nullopt;
  const double fx = (sau - sa * su / n) / var_a, cx = (su - fx * sa) / n;
  const double fy = (sbv - sb * sv / n) / var_b, cy = (sv - fy * sb) / n;
  if (!(fx > 0) || !(fy > 0)) return std::nullopt;
  // Mean squared residual from the sums: Σ(u - fx·a - cx)².
  const double res_u =
      suu - 2 * fx * sau - 2 * cx * su + fx * fx * saa + 2 * fx * cx * sa + n * cx * cx;
  const double res_v =
      svv - 2 * fy * sbv - 2 * cy * sv + fy * fy * sbb + 2 * fy * cy * sb + n * cy * cy;
  const double rms = std::sqrt(std::max(0.0, (res_u + res_v) / (2 * n)));
  if (rms > 0.5) return std::nullopt;
  CameraInfo info;
  info.width = w;
  info.height = h;
  info.fx = fx, info.fy = fy, info.cx = cx, info.cy = cy;
  info.intrinsics_source = "fitted";
  return info;
}

CameraInfo defaultIntrinsicsFor(const Cloud& cloud_camera, int width, int height) {
  std::vector<double> a, b;
  for (const auto& p : cloud_camera.points) {
    if (!std::isfinite(p.z) || p.z <= 1e-6f) continue;
    a.push_back(std::abs(p.x / p.z));
    b.push_back(std::abs(p.y / p.z));
  }
  CameraInfo info;
  info.width = width;
  info.height = height;
  info.cx = (width - 1) / 2.0;
  info.cy = (height - 1) / 2.0;
  info.fx = info.fy = 525.0 * width / 640.0;  // a Kinect-like view when the cloud says nothing
  info.intrinsics_source = "fitted";
  if (a.size() >= 10) {
    // The 99.5th percentile of the angular extent, so that a few stray points do not shrink the
    // picture.
    auto percentile = [](std::vector<double>& values) {
      const size_t k = static_cast<size_t>(0.995 * (values.size() - 1));
      std::nth_element(values.begin(), values.begin() + k, values.end());
      return values[k];
    };
    const double extent_a = percentile(a), extent_b = percentile(b);
    const double f = std::min(extent_a > 1e-9 ? 0.48 * width / extent_a : 1e9,
                              extent_b > 1e-9 ? 0.48 * height / extent_b : 1e9);
    if (f < 1e8) info.fx = info.fy = f;
  }
  return info;
}

Cloud::Ptr projectToImage(const Cloud& cloud_camera, const CameraInfo& camera) {
  if (!camera.hasIntrinsics() || camera.width <= 0 || camera.height <= 0) {
    throw std::invalid_argument("projectToImage: camera without intrinsics or size");
  }
  auto image =
      std::make_shared<Cloud>(camera.width, camera.height, pcl::PointXYZ(kNaN, kNaN, kNaN));
  image->is_dense = false;
  for (const auto& p : cloud_camera.points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || p.z <= 1e-6f) continue;
    const double u = std::round(camera.fx * p.x / p.z + camera.cx);
    const double v = std::round(camera.fy * p.y / p.z + camera.cy);
    if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) continue;
    pcl::PointXYZ& slot = image->at(static_cast<int>(u), static_cast<int>(v));
    if (!std::isfinite(slot.z) || p.z < slot.z) slot = p;
  }
  return image;
}

}  // namespace ferroclimb
