#include "ferroclimb/perception/plane_segmenter.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "ferroclimb/core/errors.h"
#include "moments.h"
#include "segment_geometry.h"

namespace ferroclimb {

using perception_internal::fitPlane;
using perception_internal::Moments;
using perception_internal::PlaneFit;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct Cell {
  Moments moments;
  PlaneFit fit;
  bool planar = false;
  int region = -1;
};

struct Region {
  Moments moments;
  PlaneFit fit;
  int cells = 0;
  int parent = -1;  // union-find for merging
};

int findRoot(std::vector<Region>& regions, int i) {
  while (regions[i].parent != i) {
    regions[i].parent = regions[regions[i].parent].parent;
    i = regions[i].parent;
  }
  return i;
}

}  // namespace

struct PlaneSegmenter::Impl {
  std::vector<Cell> cells;
  std::vector<Region> regions;
  std::vector<int> order;
  std::vector<int> queue;
  std::vector<Moments> pixel_moments;
  std::vector<double> pixel_area;
  std::vector<uint8_t> valid;
};

PlaneSegmenter::PlaneSegmenter(const PlaneSegmenterConfig& config)
    : config_(config), impl_(std::make_unique<Impl>()) {}

PlaneSegmenter::~PlaneSegmenter() = default;

PlaneSegmentation PlaneSegmenter::segment(const pcl::PointCloud<pcl::PointXYZ>& cloud) {
  const auto t_start = Clock::now();
  if (cloud.height <= 1 || cloud.width <= 1 ||
      cloud.points.size() != size_t(cloud.width) * cloud.height) {
    throw InputError("plane segmentation needs an organized cloud (width x height), got " +
                     std::to_string(cloud.width) + " x " + std::to_string(cloud.height));
  }
  const PlaneSegmenterConfig& cfg = config_;
  const int W = static_cast<int>(cloud.width), H = static_cast<int>(cloud.height);
  const int cs = cfg.cell_size_px > 0 ? cfg.cell_size_px : std::max(4, W / 53);
  const int CW = (W + cs - 1) / cs, CH = (H + cs - 1) / cs;
  auto sigma = [&](double z) { return cfg.noise_a_m + cfg.noise_b_per_m * z * z; };

  PlaneSegmentation out;
  out.width = W;
  out.height = H;
  out.labels.assign(size_t(W) * H, -1);

  // 1. Cell moments and cell planes.
  auto t0 = Clock::now();
  auto& cells = impl_->cells;
  // Pixel validity, so later passes over interior cells need not read the points again.
  auto& valid = impl_->valid;
  valid.assign(size_t(W) * H, 0);
  cells.assign(size_t(CW) * CH, Cell{});
  const pcl::PointXYZ* pts = cloud.points.data();
  for (int cy = 0; cy < CH; ++cy) {
    const int v0 = cy * cs, v1 = std::min(H, v0 + cs);
    for (int cx = 0; cx < CW; ++cx) {
      const int u0 = cx * cs, u1 = std::min(W, u0 + cs);
      // Accumulate in float relative to a reference point of the cell (its first valid pixel): the
      // offsets are small, so single precision keeps sub-millimetre accuracy and the loop
      // vectorises.
      const pcl::PointXYZ* ref = nullptr;
      for (int v = v0; v < v1 && !ref; ++v) {
        const pcl::PointXYZ* row = pts + size_t(v) * W;
        for (int u = u0; u < u1; ++u) {
          if (std::isfinite(row[u].z) && row[u].z > 0.0f) {
            ref = &row[u];
            break;
          }
        }
      }
      if (!ref) continue;
      const float rx = ref->x, ry = ref->y, rz = ref->z;
      float n = 0, sx = 0, sy = 0, sz = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
      for (int v = v0; v < v1; ++v) {
        const pcl::PointXYZ* row = pts + size_t(v) * W;
        uint8_t* valid_row = valid.data() + size_t(v) * W;
        for (int u = u0; u < u1; ++u) {
          const float z = row[u].z;
          const bool ok = z > 0.0f;  // false for NaN too
          valid_row[u] = ok;
          const float w = ok ? 1.0f : 0.0f;
          const float dx = ok ? row[u].x - rx : 0.0f, dy = ok ? row[u].y - ry : 0.0f,
                      dz = ok ? z - rz : 0.0f;
          n += w;
          sx += dx;
          sy += dy;
          sz += dz;
          xx += dx * dx;
          xy += dx * dy;
          xz += dx * dz;
          yy += dy * dy;
          yz += dy * dz;
          zz += dz * dz;
        }
      }
      Moments m;
      m.n = n;
      // Shift the moments back to the sensor origin: Σ(r+δ) = nr + Σδ, Σ(r+δ)(r+δ)ᵀ = nrrᵀ + rΣδᵀ +
      // Σδrᵀ + Σδδᵀ.
      m.sx = n * rx + sx;
      m.sy = n * ry + sy;
      m.sz = n * rz + sz;
      m.xx = n * double(rx) * rx + 2.0 * rx * sx + xx;
      m.yy = n * double(ry) * ry + 2.0 * ry * sy + yy;
      m.zz = n * double(rz) * rz + 2.0 * rz * sz + zz;
      m.xy = n * double(rx) * ry + double(rx) * sy + double(ry) * sx + xy;
      m.xz = n * double(rx) * rz + double(rx) * sz + double(rz) * sx + xz;
      m.yz = n * double(ry) * rz + double(ry) * sz + double(rz) * sy + yz;
      Cell& cell = cells[size_t(cy) * CW + cx];
      cell.moments = m;
      const double area = double(v1 - v0) * (u1 - u0);
      if (m.n < std::max(6.0, cfg.min_cell_valid_fraction * area)) continue;
      cell.fit = fitPlane(m);
      cell.planar = cell.fit.rms <= cfg.cell_rms_factor * sigma(cell.fit.centroid.z());
    }
  }
  // Far away the depth noise can exceed a cell's width: its points form a slab thicker along the
  // ray than across it, and their least-squares "plane" lies along the ray. Such a cell takes the
  // plane of the smallest block of 2×2, 4×4 or 8×8 cells around it that is wide enough for the
  // noise and planar; it keeps its own centroid.
  // Block fits are computed once per block, when a cell first needs them.
  struct BlockFit {
    bool done = false;
    bool usable = false;  // enough cells
    PlaneFit fit;
  };
  std::array<std::vector<BlockFit>, 3> block_fits;  // blocks of 2, 4, 8 cells
  auto blockFit = [&](int level, int cx, int cy) -> const BlockFit& {
    const int block = 2 << level;
    const int BW = (CW + block - 1) / block;
    auto& fits = block_fits[level];
    if (fits.empty()) fits.resize(size_t(BW) * ((CH + block - 1) / block));
    BlockFit& b = fits[size_t(cy / block) * BW + cx / block];
    if (b.done) return b;
    b.done = true;
    const int bx = (cx / block) * block, by = (cy / block) * block;
    Moments m;
    int filled = 0;
    for (int y = by; y < std::min(CH, by + block); ++y) {
      for (int x = bx; x < std::min(CW, bx + block); ++x) {
        const Moments& cm = cells[size_t(y) * CW + x].moments;
        if (cm.n < 6.0) continue;
        m.add(cm);
        ++filled;
      }
    }
    b.usable = filled >= block * block / 2;
    if (b.usable) b.fit = fitPlane(m);
    return b;
  };
  for (int cy = 0; cy < CH; ++cy) {
    for (int cx = 0; cx < CW; ++cx) {
      Cell& cell = cells[size_t(cy) * CW + cx];
      if (!(cell.fit.n > 0.0)) continue;  // too few valid pixels: no plane of its own either
      const double noise = sigma(cell.fit.centroid.z());
      if (cell.fit.spread >= cfg.min_spread_noise_ratio * noise) continue;
      cell.planar = false;
      for (int level = 0; level < 3; ++level) {
        const BlockFit& b = blockFit(level, cx, cy);
        if (!b.usable) break;
        if (b.fit.spread < cfg.min_spread_noise_ratio * noise) continue;
        if (b.fit.rms <= cfg.cell_rms_factor * noise) {
          const Eigen::Vector3d c = cell.fit.centroid;
          const double n = cell.fit.n;
          cell.fit = b.fit;
          cell.fit.centroid = c;
          cell.fit.d = -b.fit.normal.dot(c);
          cell.fit.n = n;
          cell.planar = true;
        }
        break;
      }
    }
  }
  out.timing_ms["cells"] = msSince(t0);

  // 2. Region growing over planar cells, best cells first.
  t0 = Clock::now();
  auto& order = impl_->order;
  order.clear();
  for (int i = 0; i < CW * CH; ++i) {
    if (cells[i].planar) order.push_back(i);
  }
  std::vector<float> quality(size_t(CW) * CH, 0.0f);
  for (int i : order)
    quality[i] = static_cast<float>(cells[i].fit.rms / sigma(cells[i].fit.centroid.z()));
  std::sort(order.begin(), order.end(), [&](int a, int b) { return quality[a] < quality[b]; });
  auto& regions = impl_->regions;
  regions.clear();
  auto& queue = impl_->queue;
  const double grow_normal = cfg.grow_normal_deg * kDeg;
  // A region's plane is refitted from its cells' moments once they spread wide enough for the
  // noise; before that it keeps the (block-fitted) plane of its seed.
  auto refitRegion = [&](Region& region) {
    const PlaneFit f = fitPlane(region.moments);
    if (f.spread >= cfg.min_spread_noise_ratio * sigma(f.centroid.z())) region.fit = f;
  };
  std::vector<char> seeded(size_t(CW) * CH, 0);
  for (int seed : order) {
    if (cells[seed].region >= 0 || seeded[seed]) continue;
    const int rid = static_cast<int>(regions.size());
    Region region;
    region.moments = cells[seed].moments;
    region.fit = cells[seed].fit;
    region.cells = 1;
    region.parent = rid;
    cells[seed].region = rid;
    seeded[seed] = 1;
    queue.assign(1, seed);
    int next_refit = 2;
    for (size_t qi = 0; qi < queue.size(); ++qi) {
      const int c = queue[qi];
      const int cx = c % CW, cy = c / CW;
      const int nbrs[4][2] = {{cx + 1, cy}, {cx - 1, cy}, {cx, cy + 1}, {cx, cy - 1}};
      for (const auto& nb : nbrs) {
        if (nb[0] < 0 || nb[1] < 0 || nb[0] >= CW || nb[1] >= CH) continue;
        const int j = nb[1] * CW + nb[0];
        Cell& cell = cells[j];
        if (!cell.planar || cell.region >= 0) continue;
        const double z = cell.fit.centroid.z();
        // Far away a small cell's normal is noisy: widen the normal test by its expected error.
        const double normal_tol =
            std::min(60.0 * kDeg, grow_normal + 3.0 * cell.fit.normalSigma(sigma(z)));
        if (cell.fit.normal.dot(region.fit.normal) < std::cos(normal_tol)) continue;
        const double tol = 0.01 + cfg.grow_distance_factor * sigma(z) / std::sqrt(cell.moments.n) +
                           cfg.cell_rms_factor * cell.fit.rms;
        if (std::abs(region.fit.normal.dot(cell.fit.centroid) + region.fit.d) > tol) continue;
        cell.region = rid;
        seeded[j] = 1;
        region.moments.add(cell.moments);
        ++region.cells;
        queue.push_back(j);
        if (region.cells >= next_refit) {
          refitRegion(region);
          next_refit = region.cells + std::max(1, region.cells / 4);
        }
      }
    }
    refitRegion(region);
    if (region.cells < cfg.min_region_cells) {
      for (int c : queue) cells[c].region = -1;
      continue;  // the cells stay seeded: they do not start a region of their own again
    }
    regions.push_back(region);
  }
  out.timing_ms["grow"] = msSince(t0);

  // 3. Merge regions that lie on one plane and come within two cells of each other.
  t0 = Clock::now();
  const double merge_normal = cfg.merge_normal_deg * kDeg;
  auto tryMerge = [&](int a, int b) {
    a = findRoot(regions, a);
    b = findRoot(regions, b);
    if (a == b) return;
    const PlaneFit& fa = regions[a].fit;
    const PlaneFit& fb = regions[b].fit;
    const double normal_tol = std::min(
        45.0 * kDeg, merge_normal + 3.0 * std::hypot(fa.normalSigma(sigma(fa.centroid.z())),
                                                     fb.normalSigma(sigma(fb.centroid.z()))));
    if (fa.normal.dot(fb.normal) < std::cos(normal_tol)) return;
    // The smaller region's centroid on the larger region's plane (the better determined of the
    // two), within the uncertainty of a plane fitted to that many noisy points; and the union no
    // rougher than its parts.
    const int big = regions[a].moments.n >= regions[b].moments.n ? a : b;
    const int small = big == a ? b : a;
    const PlaneFit& fbig = regions[big].fit;
    const PlaneFit& fsmall = regions[small].fit;
    const double z = fsmall.centroid.z();
    const double tol = 0.01 + cfg.merge_distance_factor * sigma(z) /
                                  std::sqrt(regions[small].moments.n / regions[small].cells);
    if (std::abs(fbig.normal.dot(fsmall.centroid) + fbig.d) > tol) return;
    Moments merged = regions[a].moments;
    merged.add(regions[b].moments);
    const PlaneFit fm = fitPlane(merged);
    if (fm.rms > 1.2 * std::max(fa.rms, fb.rms) + 0.25 * sigma(fm.centroid.z())) return;
    if (regions[b].cells > regions[a].cells) std::swap(a, b);
    regions[b].parent = a;
    regions[a].moments = merged;
    regions[a].fit = fm;
    regions[a].cells += regions[b].cells;
  };
  for (int cy = 0; cy < CH; ++cy) {
    for (int cx = 0; cx < CW; ++cx) {
      const int ra = cells[size_t(cy) * CW + cx].region;
      if (ra < 0) continue;
      for (int dy = 0; dy <= 2; ++dy) {
        for (int dx = -2; dx <= 2; ++dx) {
          if (dy == 0 && dx <= 0) continue;
          const int nx = cx + dx, ny = cy + dy;
          if (nx < 0 || nx >= CW || ny >= CH) continue;
          const int rb = cells[size_t(ny) * CW + nx].region;
          if (rb >= 0 && rb != ra) tryMerge(ra, rb);
        }
      }
    }
  }
  // Compact the surviving roots into plane indices.
  std::vector<int> plane_of_region(regions.size(), -1);
  std::vector<int> roots;
  for (size_t r = 0; r < regions.size(); ++r) {
    const int root = findRoot(regions, static_cast<int>(r));
    if (plane_of_region[root] < 0) {
      plane_of_region[root] = static_cast<int>(roots.size());
      roots.push_back(root);
    }
    plane_of_region[r] = plane_of_region[root];
  }
  std::vector<PlaneFit> region_planes(roots.size());
  for (size_t p = 0; p < roots.size(); ++p) region_planes[p] = regions[roots[p]].fit;
  std::vector<int> cell_plane(size_t(CW) * CH, -1);
  for (int i = 0; i < CW * CH; ++i) {
    if (cells[i].region >= 0) cell_plane[i] = plane_of_region[cells[i].region];
  }
  out.timing_ms["merge"] = msSince(t0);

  // 4. Pixels: each joins the nearest plane of its own or a neighbouring cell within tolerance.
  t0 = Clock::now();
  const perception_internal::Pinhole pinhole = perception_internal::estimatePinhole(cloud);
  const size_t P = roots.size();
  auto& pm = impl_->pixel_moments;
  pm.assign(P, Moments{});
  auto& parea = impl_->pixel_area;
  // Planes that may end up small enough to be dissolved (step 5) keep their pixel lists from this
  // pass.
  const double small_limit = cfg.absorb_max_fraction * double(W) * H;
  std::vector<int> small_index(P, -1), small_ids;
  for (size_t p = 0; p < P; ++p) {
    if (regions[roots[p]].moments.n < 1.5 * small_limit) {
      small_index[p] = static_cast<int>(small_ids.size());
      small_ids.push_back(static_cast<int>(p));
    }
  }
  std::vector<std::vector<int>> pixels(small_ids.size());
  parea.assign(P, 0.0);
  const double area_scale = pinhole.valid ? 1.0 / (pinhole.fx * pinhole.fy) : 0.0;
  // A cell is interior when it and its 8 neighbours belong to the same plane.
  auto interior = [&](int cx, int cy) {
    const int p = cell_plane[size_t(cy) * CW + cx];
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const int nx = cx + dx, ny = cy + dy;
        if (nx < 0 || ny < 0 || nx >= CW || ny >= CH)
          continue;  // the image border is no plane border
        if (cell_plane[size_t(ny) * CW + nx] != p) return false;
      }
    }
    return true;
  };
  // Interior cells take their moments whole; the rest (boundary cells) are assigned pixel by pixel,
  // twice: first against the planes of the cell regions, then against the planes refitted from all
  // assigned pixels. A thin surface (a stiffener's face a few cells wide) has few clean cells, so
  // its region plane is poor until refitted.
  struct BoundaryCell {
    int ci;
    int nc;
    int cand[9];
  };
  std::vector<BoundaryCell> boundary_cells;
  std::vector<Moments> pm_interior(P), pm_boundary(P);
  std::vector<double> area_interior(P, 0.0), area_boundary(P, 0.0);
  std::vector<std::vector<int>> pixels_boundary(small_ids.size());
  for (int cy = 0; cy < CH; ++cy) {
    for (int cx = 0; cx < CW; ++cx) {
      BoundaryCell bc;
      bc.ci = cy * CW + cx;
      bc.nc = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = cx + dx, ny = cy + dy;
          if (nx < 0 || ny < 0 || nx >= CW || ny >= CH) continue;
          const int p = cell_plane[size_t(ny) * CW + nx];
          if (p >= 0 && std::find(bc.cand, bc.cand + bc.nc, p) == bc.cand + bc.nc)
            bc.cand[bc.nc++] = p;
        }
      }
      if (bc.nc == 0) continue;
      const size_t ci = bc.ci;
      if (!(bc.nc == 1 && cell_plane[ci] == bc.cand[0] && cells[ci].planar && interior(cx, cy))) {
        boundary_cells.push_back(bc);
        continue;
      }
      // Inside a region a planar cell's pixels all lie within noise of the plane: take the cell's
      // moments whole.
      const int v0 = cy * cs, v1 = std::min(H, v0 + cs);
      const int u0 = cx * cs, u1 = std::min(W, u0 + cs);
      const int p = bc.cand[0];
      for (int v = v0; v < v1; ++v) {
        const size_t row = size_t(v) * W;
        int32_t* labels = out.labels.data() + row;
        const uint8_t* ok = valid.data() + row;
        for (int u = u0; u < u1; ++u) labels[u] = ok[u] ? p : -1;
        if (small_index[p] >= 0) {
          for (int u = u0; u < u1; ++u) {
            if (ok[u]) pixels[small_index[p]].push_back(static_cast<int>(row) + u);
          }
        }
      }
      const Moments& m = cells[ci].moments;
      pm_interior[p].add(m);
      if (area_scale > 0.0) {
        const Eigen::Vector3d c = m.mean();
        const double cos_incidence =
            std::abs(region_planes[p].normal.dot(c)) / c.norm();  // ray ≈ centroid
        area_interior[p] += m.zz * area_scale / std::max(cos_incidence, 0.05);
      }
    }
  }
  auto assignBoundary = [&](const std::vector<PlaneFit>& planes) {
    std::fill(pm_boundary.begin(), pm_boundary.end(), Moments{});
    std::fill(area_boundary.begin(), area_boundary.end(), 0.0);
    for (auto& list : pixels_boundary) list.clear();
    for (const BoundaryCell& bc : boundary_cells) {
      const int cx = bc.ci % CW, cy = bc.ci / CW;
      const int v0 = cy * cs, v1 = std::min(H, v0 + cs);
      const int u0 = cx * cs, u1 = std::min(W, u0 + cs);
      double zz_local[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
      for (int v = v0; v < v1; ++v) {
        for (int u = u0; u < u1; ++u) {
          const size_t idx = size_t(v) * W + u;
          if (!valid[idx]) continue;
          const pcl::PointXYZ& pt = pts[idx];
          const Eigen::Vector3d p(pt.x, pt.y, pt.z);
          double best_dist = cfg.pixel_distance_factor * sigma(p.z());
          int best_k = -1;
          for (int k = 0; k < bc.nc; ++k) {
            const PlaneFit& f = planes[bc.cand[k]];
            const double dist = std::abs(f.normal.dot(p) + f.d);
            if (dist <= best_dist) {
              best_dist = dist;
              best_k = k;
            }
          }
          if (best_k < 0) {
            out.labels[idx] = -1;
            continue;
          }
          const int best = bc.cand[best_k];
          out.labels[idx] = best;
          pm_boundary[best].add(p.x(), p.y(), p.z());
          if (small_index[best] >= 0)
            pixels_boundary[small_index[best]].push_back(static_cast<int>(idx));
          zz_local[best_k] += p.z() * p.z();
        }
      }
      // A pixel covers z²/(fx·fy)/cos(incidence); the incidence varies little across a cell.
      if (area_scale > 0.0) {
        const Eigen::Vector3d ray =
            Eigen::Vector3d(0.5 * (u0 + u1) - pinhole.cx, 0.5 * (v0 + v1) - pinhole.cy, pinhole.fx)
                .normalized();
        for (int k = 0; k < bc.nc; ++k) {
          if (zz_local[k] == 0.0) continue;
          const double cos_incidence = std::abs(planes[bc.cand[k]].normal.dot(ray));
          area_boundary[bc.cand[k]] += zz_local[k] * area_scale / std::max(cos_incidence, 0.05);
        }
      }
    }
  };
  assignBoundary(region_planes);
  std::vector<PlaneFit> refit(P);
  for (size_t p = 0; p < P; ++p) {
    Moments m = pm_interior[p];
    m.add(pm_boundary[p]);
    refit[p] = m.n >= 3 ? fitPlane(m) : region_planes[p];
  }
  assignBoundary(refit);
  for (size_t p = 0; p < P; ++p) {
    pm[p] = pm_interior[p];
    pm[p].add(pm_boundary[p]);
    parea[p] = area_interior[p] + area_boundary[p];
  }
  for (size_t k = 0; k < pixels.size(); ++k) {
    pixels[k].insert(pixels[k].end(), pixels_boundary[k].begin(), pixels_boundary[k].end());
  }
  // Planes that meet in a boundary cell merge when one plane fits their pixels as well as each fits
  // its own: far from the sensor a surface's cells are too noisy to grow as one region, but its
  // pieces fit together. The test is on the residuals, so parallel surfaces a step apart or
  // surfaces meeting at an angle stay apart.
  {
    std::vector<int> root(P);
    std::iota(root.begin(), root.end(), 0);
    auto find = [&](int a) {
      while (root[a] != a) a = root[a] = root[root[a]];
      return a;
    };
    const double cos_max = std::cos(cfg.pixel_merge_max_angle_deg * kDeg);
    bool merged_any = false;
    // Each adjacent pair once; plane fits cached and refreshed only when a plane grows by a merge.
    std::vector<std::pair<int, int>> pairs;
    for (const BoundaryCell& bc : boundary_cells) {
      for (int i = 0; i < bc.nc; ++i) {
        for (int j = i + 1; j < bc.nc; ++j) {
          pairs.emplace_back(std::min(bc.cand[i], bc.cand[j]), std::max(bc.cand[i], bc.cand[j]));
        }
      }
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    std::vector<PlaneFit> fit(P);
    std::vector<char> fit_valid(P, 0);
    auto fitOf = [&](int p) -> const PlaneFit& {
      if (!fit_valid[p]) {
        fit[p] = fitPlane(pm[p]);
        fit_valid[p] = 1;
      }
      return fit[p];
    };
    for (const auto& [pa, pb] : pairs) {
      int a = find(pa), b = find(pb);
      if (a == b || pm[a].n < 3 || pm[b].n < 3) continue;
      const PlaneFit& fa = fitOf(a);
      const PlaneFit& fb = fitOf(b);
      if (fa.normal.dot(fb.normal) < cos_max) continue;
      Moments m = pm[a];
      m.add(pm[b]);
      const PlaneFit fm = fitPlane(m);
      if (fm.rms > cfg.pixel_merge_rms_ratio * std::max(fa.rms, fb.rms)) continue;
      if (pm[b].n > pm[a].n) std::swap(a, b);
      root[b] = a;
      pm[a] = m;
      pm[b] = Moments{};
      fit[a] = fm;
      parea[a] += parea[b];
      parea[b] = 0.0;
      if (small_index[a] >= 0 && small_index[b] >= 0) {
        auto& la = pixels[small_index[a]];
        auto& lb = pixels[small_index[b]];
        la.insert(la.end(), lb.begin(), lb.end());
        lb.clear();
      } else if (small_index[b] >= 0) {
        pixels[small_index[b]].clear();  // a is large: b's pixels need no list any more
      }
      merged_any = true;
    }
    if (merged_any) {
      for (auto& l : out.labels) {
        if (l >= 0) l = find(l);
      }
    }
  }
  out.timing_ms["pixels"] = msSince(t0);
  const auto t_absorb = Clock::now();
  // 5. Dissolve small planes that larger neighbours explain. Cells straddling a corner or an edge
  // can fit a plane of their own, tilted between the two true surfaces; their pixels belong to
  // those surfaces.
  {
    // Only planes still small after the pixel pass; their pixel lists were kept.
    small_ids.erase(std::remove_if(small_ids.begin(), small_ids.end(),
                                   [&](int p) { return !(pm[p].n > 0 && pm[p].n < small_limit); }),
                    small_ids.end());
    std::sort(small_ids.begin(), small_ids.end(), [&](int a, int b) { return pm[a].n < pm[b].n; });
    std::vector<int> cand;
    std::vector<PlaneFit> cand_fit;
    for (const int p : small_ids) {
      const std::vector<int>& px = pixels[small_index[p]];
      cand.clear();
      const int r = 3;
      for (size_t i = 0; i < px.size(); i += 8) {
        const int u = px[i] % W, v = px[i] / W;
        const int probes[4][2] = {{u + r, v}, {u - r, v}, {u, v + r}, {u, v - r}};
        for (const auto& q : probes) {
          if (q[0] < 0 || q[1] < 0 || q[0] >= W || q[1] >= H) continue;
          const int l = out.labels[size_t(q[1]) * W + q[0]];
          if (l >= 0 && l != p && pm[l].n > pm[p].n &&
              std::find(cand.begin(), cand.end(), l) == cand.end()) {
            cand.push_back(l);
          }
        }
      }
      if (cand.empty()) continue;
      cand_fit.clear();
      for (int c : cand) cand_fit.push_back(fitPlane(pm[c]));
      auto bestOf = [&](int idx) {
        const pcl::PointXYZ& pt = pts[idx];
        const Eigen::Vector3d q(pt.x, pt.y, pt.z);
        double best_dist = cfg.pixel_distance_factor * sigma(q.z());
        int best = -1;
        for (size_t k = 0; k < cand.size(); ++k) {
          const double dist = std::abs(cand_fit[k].normal.dot(q) + cand_fit[k].d);
          if (dist <= best_dist) {
            best_dist = dist;
            best = static_cast<int>(k);
          }
        }
        return best;
      };
      // Decide on a sample of the pixels; most small planes on real data are not absorbed.
      size_t explained = 0, sampled = 0;
      for (size_t i = 0; i < px.size(); i += 4, ++sampled) explained += bestOf(px[i]) >= 0;
      if (explained < cfg.absorb_explained_fraction * sampled) continue;
      for (int idx : px) {
        const int k = bestOf(idx);
        if (k < 0) {
          out.labels[idx] = -1;
          continue;
        }
        const int c = cand[k];
        const pcl::PointXYZ& pt = pts[idx];
        const Eigen::Vector3d q(pt.x, pt.y, pt.z);
        out.labels[idx] = c;
        pm[c].add(q.x(), q.y(), q.z());
        if (area_scale > 0.0) {
          const double cos_incidence = std::abs(cand_fit[k].normal.dot(q)) / q.norm();
          parea[c] += q.z() * q.z() * area_scale / std::max(cos_incidence, 0.05);
        }
        if (small_index[c] >= 0) pixels[small_index[c]].push_back(idx);
      }
      pm[p] = Moments{};
      parea[p] = 0.0;
    }
  }

  out.timing_ms["absorb"] = msSince(t_absorb);
  // 6. One surface seen in pieces (a plate on both sides of a stiffener that hides part of it) is
  // one plane: pieces that need not touch merge when they are parallel and one plane fits their
  // pixels as well as each its own.
  std::vector<int> merged_into(P, -1);
  {
    std::vector<int> live;
    std::vector<PlaneFit> fits(P);
    for (size_t p = 0; p < P; ++p) {
      if (pm[p].n < cfg.min_plane_pixels) continue;
      live.push_back(static_cast<int>(p));
      fits[p] = fitPlane(pm[p]);
    }
    std::sort(live.begin(), live.end(), [&](int a, int b) { return pm[a].n > pm[b].n; });
    const double cos_max = std::cos(cfg.merge_normal_deg * kDeg);
    for (size_t i = 0; i < live.size(); ++i) {
      const int a = live[i];
      if (merged_into[a] >= 0) continue;
      for (size_t j = i + 1; j < live.size(); ++j) {
        const int b = live[j];
        if (merged_into[b] >= 0) continue;
        const PlaneFit& fa = fits[a];
        const PlaneFit& fb = fits[b];
        if (fa.normal.dot(fb.normal) < cos_max) continue;
        // A cheap offset test first: b's centroid on a's plane within a few of their RMS.
        if (std::abs(fa.normal.dot(fb.centroid) + fa.d) > 4.0 * std::max(fa.rms, fb.rms)) continue;
        Moments m = pm[a];
        m.add(pm[b]);
        const PlaneFit fm = fitPlane(m);
        if (fm.rms > cfg.pixel_merge_rms_ratio * std::max(fa.rms, fb.rms)) continue;
        pm[a] = m;
        fits[a] = fm;
        parea[a] += parea[b];
        pm[b] = Moments{};
        merged_into[b] = a;
      }
    }
  }

  // Refit from the inlier pixels; drop small planes and renumber.
  std::vector<int> final_id(P, -1);
  for (size_t p = 0; p < P; ++p) {
    if (pm[p].n < cfg.min_plane_pixels || pm[p].n == 0) continue;
    const PlaneFit f = fitPlane(pm[p]);
    PlaneSegment seg;
    seg.id = static_cast<int>(out.planes.size());
    seg.normal = f.normal;
    seg.d = f.d;
    seg.centroid = f.centroid;
    seg.inliers = static_cast<int>(pm[p].n);
    seg.rms_m = f.rms;
    seg.area_m2 = parea[p];
    seg.mean_depth_m = f.centroid.z();
    final_id[p] = seg.id;
    out.planes.push_back(seg);
  }
  bool renumbered = false;
  for (size_t p = 0; p < P; ++p) {
    if (merged_into[p] >= 0) {
      final_id[p] = final_id[merged_into[p]];
      renumbered = true;
    }
    renumbered |= final_id[p] != static_cast<int>(p) && pm[p].n > 0;
  }
  if (renumbered) {
    for (auto& l : out.labels) {
      if (l >= 0) l = final_id[l];
    }
  }
  out.timing_ms["refine"] = msSince(t0);

  if (cfg.compute_boundaries && pinhole.valid) {
    t0 = Clock::now();
    perception_internal::computeBoundaries(out, pinhole);
    out.timing_ms["boundaries"] = msSince(t0);
  }
  if (cfg.compute_corners) {
    t0 = Clock::now();
    perception_internal::computeCorners(out, cloud, cfg.corner_min_angle_deg,
                                        cfg.corner_adjacency_px);
    out.timing_ms["corners"] = msSince(t0);
  }
  out.timing_ms["total"] = msSince(t_start);
  return out;
}

}  // namespace ferroclimb
