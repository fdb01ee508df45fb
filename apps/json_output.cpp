#include "json_output.h"

namespace ferroclimb::apps {

nlohmann::json toJson(const FramePerception& fp) {
  using nlohmann::json;
  const PlaneSegmentation& seg = fp.segmentation;
  json planes = json::array();
  for (const auto& p : seg.planes) {
    json boundary = json::array();
    for (const auto& b : p.boundary) boundary.push_back(toJson(b));
    json plane = {{"id", p.id},
                  {"normal", toJson(p.normal)},
                  {"d", p.d},
                  {"centroid", toJson(p.centroid)},
                  {"inliers", p.inliers},
                  {"rms", p.rms_m},
                  {"area", p.area_m2},
                  {"boundary", boundary}};
    if (static_cast<size_t>(p.id) < fp.quality.size()) {
      const SegmentQuality& q = fp.quality[p.id];
      size_t edge = 0;
      for (const auto& patch : q.patches) edge += patch.at_edge;
      plane["quality"] = {{"flatness_rms_m", q.flatness_rms_m}, {"roughness_m", q.roughness_m},
                          {"hole_fraction", q.hole_fraction},   {"adhesion", q.adhesion},
                          {"patches", q.patches.size()},        {"edge_patches", edge}};
    }
    planes.push_back(plane);
  }
  json corners = json::array();
  for (const auto& c : seg.corners) {
    corners.push_back({{"planes", {c.plane_a, c.plane_b}},
                       {"type", c.type == CornerType::kConcave ? "concave" : "convex"},
                       {"point", toJson(c.point)},
                       {"direction", toJson(c.direction)},
                       {"angle_deg", c.angle_deg},
                       {"distance_m", c.distance_m},
                       {"start", toJson(c.start)},
                       {"end", toJson(c.end)}});
  }
  json out = {{"planes", planes},          {"corners", corners}, {"timing_ms", seg.timing_ms},
              {"organized", fp.organized}, {"width", seg.width}, {"height", seg.height}};
  if (fp.upcoming && fp.upcoming->found) {
    const UpcomingSurface& u = *fp.upcoming;
    out["upcoming_surface"] = {{"normal", toJson(u.normal)},
                               {"d", u.d},
                               {"centroid", toJson(u.centroid)},
                               {"rms", u.rms_m},
                               {"points", u.points},
                               {"axis_distance_m", u.axis_distance_m}};
  }
  if (fp.corner_ahead) {
    const CornerLine& c = seg.corners[*fp.corner_ahead];
    out["corner_ahead"] = {
        {"corner", *fp.corner_ahead}, {"distance_m", c.distance_m}, {"angle_deg", c.angle_deg}};
  }
  return out;
}

}  // namespace ferroclimb::apps
