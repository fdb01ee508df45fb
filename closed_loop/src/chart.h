#pragma once
// A small charting helper for the closed-loop plots, drawn with OpenCV: a figure (white canvas,
// title, a legend row) holding panels (ChartAxes) with ranges on 1-2-5 x 10^n ticks, grid, labels,
// line series that skip NaNs, markers, shaded bands, reference lines, box plots and histogram bars.
// Private to closed_loop; OpenCV stays out of the part's public headers.

#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

namespace ferroclimb::chart {

/// BGR colours that tell series apart (a colour-blind-friendly set) plus greys.
namespace colour {
inline const cv::Scalar kBlue(180, 119, 31);
inline const cv::Scalar kOrange(14, 127, 255);
inline const cv::Scalar kGreen(44, 160, 44);
inline const cv::Scalar kRed(40, 39, 214);  // reserved for violations in the contact-force chart
inline const cv::Scalar kPurple(189, 103, 148);
inline const cv::Scalar kBrown(75, 86, 140);
inline const cv::Scalar kTeal(207, 190, 23);
inline const cv::Scalar kGrey(127, 127, 127);
inline const cv::Scalar kLightGrey(225, 225, 225);
inline const cv::Scalar kText(40, 40, 40);
inline const cv::Scalar kWhite(255, 255, 255);
}  // namespace colour

/// How a line is stroked.
struct LineStyle {
  cv::Scalar colour = colour::kBlue;
  int thickness = 2;
  bool dashed = false;
};

enum class Marker { kCircle, kSquare, kDiamond, kTriangleUp, kCross };

/// Whether an axis margin is added at an edge that is exactly zero: magnitudes and counts keep
/// zero at the edge of their axis.
enum class ZeroEdge { kPad, kKeep };

/// Closed interval of data values; grows with include() and ignores NaN and infinity.
struct Range {
  double lo = 0.0;
  double hi = -1.0;  // empty until something is included

  bool empty() const { return !(lo <= hi); }
  void include(double value);
  void include(const std::vector<double>& values);
  void include(const Range& other);
  /// A range fit for an axis: an empty range becomes [0, 1], a zero-width one is widened around
  /// its value, and `margin` (fraction of the span) is added on both sides (with kKeep, not on a
  /// side that is exactly zero).
  Range usable(double margin, ZeroEdge zero = ZeroEdge::kPad) const;
};

/// Tick values on a 1-2-5 x 10^n step, with the decimals needed to print them.
struct Ticks {
  std::vector<double> values;
  double step = 1.0;
  int decimals = 0;
};

/// The 1-2-5 x 10^n step closest to span / target_count.
double niceStep(double span, int target_count);
/// Ticks inside [lo, hi] on niceStep(hi - lo, target_count).
Ticks niceTicks(double lo, double hi, int target_count);
/// `value` printed with `decimals` decimals (no "-0").
std::string formatTick(double value, int decimals);

enum class HAlign { kLeft, kCentre, kRight };
enum class VAlign { kTop, kMiddle, kBaseline, kBottom };

/// Anti-aliased Hershey text at `anchor`, aligned as asked.
void drawText(cv::Mat& image, const std::string& text, cv::Point anchor, double scale,
              const cv::Scalar& colour, int thickness = 1, HAlign h = HAlign::kLeft,
              VAlign v = VAlign::kBaseline);
/// Text turned 90 degrees counter-clockwise (read bottom to top), centred on `centre`. Drawn over
/// a light background.
void drawVerticalText(cv::Mat& image, const std::string& text, cv::Point centre, double scale,
                      const cv::Scalar& colour, int thickness = 1);
int textWidth(const std::string& text, double scale, int thickness = 1);

/// One entry of a legend row: a line, a shaded band, a marker or a box, then its label.
struct LegendEntry {
  enum class Kind { kLine, kBand, kMarker, kBox, kText };
  Kind kind = Kind::kLine;
  std::string label;
  LineStyle style;
  Marker marker = Marker::kCircle;
  cv::Scalar fill = colour::kLightGrey;
  double band_alpha = 0.35;
};

/// A picture of `width` x `height` pixels: a title line, a smaller subtitle, legend rows, panels.
class Figure {
 public:
  Figure(int width, int height);

  /// Title and subtitle at the top; returns the first free row below them.
  int drawTitle(const std::string& title, const std::string& subtitle);
  /// Legend entries centred in rows from row `top`, wrapped to the width; returns the first free
  /// row below them.
  int drawLegend(const std::vector<LegendEntry>& entries, int top);

  cv::Mat& image() { return image_; }
  const cv::Mat& image() const { return image_; }
  int width() const { return image_.cols; }
  int height() const { return image_.rows; }

 private:
  cv::Mat image_;
};

/// Statistics of one box in a box plot.
struct BoxStats {
  double p5 = 0, q1 = 0, median = 0, q3 = 0, p95 = 0, max = 0;
  int count = 0;
};
/// Box statistics of the finite values of `values` (count 0 if there are none).
BoxStats boxStats(std::vector<double> values);
/// The `fraction` quantile (0..1) of sorted finite values, linearly interpolated.
double quantileOfSorted(const std::vector<double>& sorted, double fraction);

/// One panel of a figure: a plot area inside `area` (which also holds the tick labels, the axis
/// labels and the panel title), data ranges and the mapping from data to pixels. Set the ranges
/// and labels, call drawFrame(), then draw data; everything is clipped to the plot area.
class ChartAxes {
 public:
  struct Margins {
    int left = 74, right = 16, top = 30, bottom = 48;
  };
  ChartAxes(Figure& figure, const cv::Rect& area, std::string title);
  ChartAxes(Figure& figure, const cv::Rect& area, std::string title, const Margins& margins);

  /// Data ranges: usable(margin) is applied, then with `snap` the range is widened to whole ticks.
  void setX(const Range& range, bool snap, double margin = 0.0, ZeroEdge zero = ZeroEdge::kPad);
  void setY(const Range& range, bool snap, double margin = 0.0, ZeroEdge zero = ZeroEdge::kPad);
  /// Widens one range so that a metre is as long on x as on y.
  void equalAspect();
  void setXLabel(std::string label) { x_label_ = std::move(label); }
  void setYLabel(std::string label) { y_label_ = std::move(label); }
  /// Categories on x instead of numeric ticks: (position, label), no vertical grid.
  void setXCategories(std::vector<std::pair<double, std::string>> categories);
  /// A second row of labels under the categories, e.g. the leg of a group of joints.
  void setXGroups(std::vector<std::pair<double, std::string>> groups);
  /// A right-hand axis showing y * factor in other units.
  void setSecondaryY(double factor, std::string label);

  /// Background, grid, frame, ticks, tick labels, axis labels and panel title.
  void drawFrame();

  /// A line through the points; NaN in x or y breaks it, a point alone is drawn as a dot.
  void line(const std::vector<double>& x, const std::vector<double>& y, const LineStyle& style);
  void markers(const std::vector<double>& x, const std::vector<double>& y, Marker marker,
               const cv::Scalar& colour, int radius_px);
  /// A translucent vertical band over the full height between x0 and x1.
  void xBand(double x0, double x1, const cv::Scalar& colour, double alpha);
  /// A strip `height_px` high along the bottom edge between x0 and x1 (at least 3 px wide), to
  /// mark when something happened.
  void xStrip(double x0, double x1, const cv::Scalar& colour, int height_px);
  /// A horizontal reference line; `label` (optional) is written at its right end, above it.
  void hLine(double y, const LineStyle& style, const std::string& label = "");
  void vLine(double x, const LineStyle& style);
  /// A box at x: quartile box (filled), median bar, 5-95 % whiskers, the maximum as a cross.
  void box(double x, double half_width, const BoxStats& stats, const cv::Scalar& edge,
           const cv::Scalar& fill);
  /// Histogram bars: bar i spans [edges[i], edges[i+1]] on y and [0, counts[i]] on x when
  /// `horizontal`, otherwise the other way round.
  void bars(const std::vector<double>& edges, const std::vector<double>& counts,
            const cv::Scalar& fill, bool horizontal);
  /// Text at a data point (clipped to the plot area).
  void text(double x, double y, const std::string& text, const cv::Scalar& colour, HAlign h,
            VAlign v, double scale = 0.42);
  /// A line of text at the top-left corner inside the plot area, on a white patch.
  void note(const std::string& text, const cv::Scalar& colour, int line = 0);

  const cv::Rect& plotRect() const { return plot_; }
  cv::Point2d toPixel(double x, double y) const;  ///< in plot-area pixels
  const Range& xRange() const { return x_; }
  const Range& yRange() const { return y_; }

 private:
  void polyline(const std::vector<cv::Point2d>& points, const LineStyle& style);
  cv::Mat plotImage() { return figure_.image()(plot_); }

  Figure& figure_;
  cv::Rect area_;
  cv::Rect plot_;
  std::string title_;
  std::string x_label_, y_label_;
  Range x_{0, 1}, y_{0, 1};
  std::vector<std::pair<double, std::string>> x_categories_;
  std::vector<std::pair<double, std::string>> x_groups_;
  double secondary_factor_ = 0.0;
  std::string secondary_label_;
};

}  // namespace ferroclimb::chart
