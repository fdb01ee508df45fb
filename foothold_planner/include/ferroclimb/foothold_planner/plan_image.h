#pragma once
// Debug pictures of a planning result on the unfolded net of the surfaces it uses (PlanNet,
// plan_net_image.h): the map's surface voxels of each face laid flat, shaded by adhesion, the
// corner lines the net folds about (concave and convex), the body path projected into the net, the
// support triangle of every swing, footholds numbered by step and coloured by leg, rejected
// candidate footholds coloured by the reason they failed, a legend and a scale bar. Curved
// surfaces fall back to an orthographic view, which the picture says. One picture for the whole
// plan, or one per step (that step's support triangle, swing, rejected candidates and the stance
// so far).

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "ferroclimb/foothold_planner/foothold_planner.h"
#include "ferroclimb/foothold_planner/plan_net_image.h"

namespace ferroclimb {

/// Where the plan pictures draw net points: the area left of the legend, scaled (same scale on
/// both axes) and centred to hold the plan's footholds, rejected candidates, body path and goal
/// with a margin. Pixel x right, y down.
class PlanImageFrame {
 public:
  static constexpr int kLegendWidth_px = 340;
  PlanImageFrame(const PlanNet& net, const PlanRequest& request, const PlanResult& result,
                 int width_px, int height_px);
  Eigen::Vector2d pixel(const Eigen::Vector2d& p_net) const;
  double pixelsPerMetre() const { return scale_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  int width_, height_;
  double scale_ = 1.0;
  Eigen::Vector2d centre_net_ = Eigen::Vector2d::Zero();
};

/// Colour of a leg's footholds in the pictures, RGB.
std::array<uint8_t, 3> planLegColourRgb(Leg leg);
/// Colour of a rejection reason's markers, RGB.
std::array<uint8_t, 3> planRejectColourRgb(RejectReason reason);

/// A picture in memory: rows top to bottom, 3 bytes (R, G, B) per pixel.
struct PlanPicture {
  int width_px = 0;
  int height_px = 0;
  std::vector<uint8_t> rgb;

  std::array<uint8_t, 3> at(int x, int y) const {
    const size_t i = 3 * (static_cast<size_t>(y) * width_px + x);
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

/// The picture of the whole plan (what writePlanImage() writes).
PlanPicture renderPlanImage(const SurfaceMap& map, const PlanRequest& request,
                            const PlanResult& result, int width_px = 1400, int height_px = 1000);
/// The picture of step `step` of result.plan (what writePlanStepImages() writes for it).
PlanPicture renderPlanStepImage(const SurfaceMap& map, const PlanRequest& request,
                                const PlanResult& result, size_t step, int width_px = 1400,
                                int height_px = 1000);

/// Writes the picture of the whole plan as PNG, atomically. Throws RunError if the file cannot be
/// written.
void writePlanImage(const std::string& path, const SurfaceMap& map, const PlanRequest& request,
                    const PlanResult& result, int width_px = 1400, int height_px = 1000);

/// Writes one picture per step of result.plan (for a failed plan, its partial sequence) into
/// `dir` as step_000.png, step_001.png, … (each atomically), creating `dir`; older step_NNN.png
/// beyond the new count are removed. Progress lines go to `progress` if given. Returns the number
/// of pictures. Throws InputError if `dir` cannot be created, RunError if a file cannot be written.
int writePlanStepImages(const std::string& dir, const SurfaceMap& map, const PlanRequest& request,
                        const PlanResult& result, std::ostream* progress = nullptr,
                        int width_px = 1400, int height_px = 1000);

}  // namespace ferroclimb
