#include "ferroclimb/perception/segmentation_score.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace ferroclimb {

ScoreTotals addUp(const std::vector<SegmentationScore>& scores, double near_m) {
  ScoreTotals t;
  int errors = 0;
  for (const auto& s : scores) {
    t.sum.truth_regions += s.truth_regions;
    t.sum.correct += s.correct;
    t.sum.over_segmented += s.over_segmented;
    t.sum.under_segmented += s.under_segmented;
    t.sum.missed += s.missed;
    t.sum.noise += s.noise;
    for (const auto& e : s.errors) {
      t.mean_normal_error_deg += e.normal_error_deg;
      ++errors;
      t.max_normal_error_deg = std::max(t.max_normal_error_deg, e.normal_error_deg);
      if (e.mean_depth_m <= near_m)
        t.max_offset_error_m = std::max(t.max_offset_error_m, e.offset_error_m);
    }
  }
  if (errors > 0) t.mean_normal_error_deg /= errors;
  return t;
}

std::vector<TruthPlane> truthInCameraFrame(const std::vector<TruthPlane>& planes_world,
                                           const Eigen::Isometry3d& T_wc,
                                           std::vector<int>& labels) {
  std::map<int, int> alias;  // truth id → id it is merged under
  std::vector<TruthPlane> out;
  const Eigen::Matrix3d R_cw = T_wc.linear().transpose();
  for (size_t i = 0; i < planes_world.size(); ++i) {
    const TruthPlane& p = planes_world[i];
    alias[p.id] = p.id;
    for (size_t j = 0; j < i; ++j) {
      const TruthPlane& q = planes_world[j];
      if (q.normal.dot(p.normal) > std::cos(1e-3) && std::abs(q.d - p.d) < 1e-3) {
        alias[p.id] = alias[q.id];
        break;
      }
    }
    if (alias[p.id] != p.id) continue;
    TruthPlane c;
    c.id = p.id;
    c.normal = R_cw * p.normal;
    c.d = p.d + p.normal.dot(T_wc.translation());
    out.push_back(c);
  }
  for (int& l : labels) {
    const auto it = alias.find(l);
    if (it != alias.end()) l = it->second;
  }
  return out;
}

SegmentationScore scoreSegmentation(const PlaneSegmentation& seg,
                                    const std::vector<int>& truth_labels,
                                    const std::vector<TruthPlane>& truth, double min_fraction,
                                    double T) {
  SegmentationScore score;
  const size_t N = std::min(seg.labels.size(), truth_labels.size());
  std::map<int, int> truth_size, detected_size;
  std::map<std::pair<int, int>, int> overlap;  // (truth, detected) → pixels
  for (size_t i = 0; i < N; ++i) {
    const int t = truth_labels[i], d = seg.labels[i];
    if (t >= 0) ++truth_size[t];
    if (d >= 0) ++detected_size[d];
    if (t >= 0 && d >= 0) ++overlap[{t, d}];
  }
  const double min_pixels = min_fraction * double(N);
  std::map<int, const TruthPlane*> truth_by_id;
  for (const auto& tp : truth) truth_by_id[tp.id] = &tp;
  std::map<int, bool> detected_used;
  // Scored: truth ids listed in `truth` (planes) that cover enough of the image. Other truth ids
  // (curved faces, slivers) are neither scored nor make detections on them noise.
  auto scored = [&](int t) { return truth_by_id.count(t) && truth_size[t] >= min_pixels; };
  for (const auto& [t, tsize] : truth_size) {
    if (!scored(t)) continue;
    ++score.truth_regions;
    // Detected regions that lie mostly (≥ T of their pixels) inside this truth region.
    std::vector<std::pair<int, int>> inside;  // (detected, overlap)
    for (const auto& [key, count] : overlap) {
      if (key.first != t) continue;
      if (count >= T * detected_size[key.second]) inside.emplace_back(key.second, count);
    }
    bool classified = false;
    for (const auto& [d, count] : inside) {
      if (count >= T * tsize) {  // one region covers it: correct detection
        ++score.correct;
        detected_used[d] = true;
        classified = true;
        const auto it = truth_by_id.find(t);
        if (it != truth_by_id.end()) {
          const PlaneSegment& p = seg.planes[d];
          Eigen::Vector3d n = it->second->normal;
          double dt = it->second->d;
          if (n.dot(p.normal) < 0) {
            n = -n;
            dt = -dt;
          }
          PlaneError e;
          e.truth_id = t;
          e.plane_id = d;
          e.normal_error_deg =
              std::acos(std::clamp(n.dot(p.normal), -1.0, 1.0)) * 180.0 / 3.14159265358979323846;
          e.offset_error_m = std::abs(p.d - dt);
          e.mean_depth_m = p.mean_depth_m;
          e.truth_pixels = tsize;
          score.errors.push_back(e);
        }
        break;
      }
    }
    if (classified) continue;
    int covered = 0;
    for (const auto& [d, count] : inside) covered += count;
    if (inside.size() >= 2 && covered >= T * tsize) {
      ++score.over_segmented;
      for (const auto& [d, count] : inside) detected_used[d] = true;
      continue;
    }
    // Under-segmentation: one detected region holding ≥ T of this truth region and of several truth
    // regions.
    bool under = false;
    for (const auto& [key, count] : overlap) {
      if (key.first != t || count < T * tsize) continue;
      under = true;
      detected_used[key.second] = true;
    }
    if (under) {
      ++score.under_segmented;
      continue;
    }
    ++score.missed;
  }
  for (const auto& [d, dsize] : detected_size) {
    if (detected_used.count(d)) continue;
    // A detection inside unscored truth regions is not noise.
    int in_small = 0;
    for (const auto& [key, count] : overlap) {
      if (key.second == d && !scored(key.first)) in_small += count;
    }
    if (in_small >= T * dsize) continue;
    ++score.noise;
  }
  return score;
}

}  // namespace ferroclimb
