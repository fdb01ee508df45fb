#include "chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace ferroclimb::chart {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr int kShift = 4;  // sub-pixel bits for anti-aliased drawing
constexpr double kSub = 1 << kShift;
constexpr double kTickScale = 0.45;
constexpr double kLabelScale = 0.5;
constexpr double kPanelTitleScale = 0.55;
const cv::Scalar kGrid(232, 232, 232);
const cv::Scalar kFrame(150, 150, 150);
const cv::Scalar kZeroLine(175, 175, 175);

// Far-away points are clamped so that the fixed-point coordinates cannot overflow; OpenCV clips the
// rest to the image.
cv::Point fixedPoint(const cv::Point2d& p) {
  const double limit = 1e5;
  return {static_cast<int>(std::lround(std::clamp(p.x, -limit, limit) * kSub)),
          static_cast<int>(std::lround(std::clamp(p.y, -limit, limit) * kSub))};
}

bool finite(double v) { return std::isfinite(v); }

void drawMarker(cv::Mat& image, const cv::Point2d& centre, Marker marker, const cv::Scalar& colour,
                int radius) {
  const double r = radius;
  switch (marker) {
    case Marker::kCircle:
      cv::circle(image, fixedPoint(centre), static_cast<int>(r * kSub), colour, cv::FILLED,
                 cv::LINE_AA, kShift);
      return;
    case Marker::kSquare: {
      const std::vector<cv::Point> square = {
          fixedPoint(centre + cv::Point2d(-r, -r)), fixedPoint(centre + cv::Point2d(r, -r)),
          fixedPoint(centre + cv::Point2d(r, r)), fixedPoint(centre + cv::Point2d(-r, r))};
      cv::fillConvexPoly(image, square, colour, cv::LINE_AA, kShift);
      return;
    }
    case Marker::kDiamond: {
      const double d = r * 1.3;
      const std::vector<cv::Point> diamond = {
          fixedPoint(centre + cv::Point2d(0, -d)), fixedPoint(centre + cv::Point2d(d, 0)),
          fixedPoint(centre + cv::Point2d(0, d)), fixedPoint(centre + cv::Point2d(-d, 0))};
      cv::fillConvexPoly(image, diamond, colour, cv::LINE_AA, kShift);
      return;
    }
    case Marker::kTriangleUp: {
      const double d = r * 1.3;
      const std::vector<cv::Point> triangle = {fixedPoint(centre + cv::Point2d(0, -d)),
                                               fixedPoint(centre + cv::Point2d(d, 0.8 * d)),
                                               fixedPoint(centre + cv::Point2d(-d, 0.8 * d))};
      cv::fillConvexPoly(image, triangle, colour, cv::LINE_AA, kShift);
      return;
    }
    case Marker::kCross:
      cv::line(image, fixedPoint(centre + cv::Point2d(-r, -r)),
               fixedPoint(centre + cv::Point2d(r, r)), colour, 2, cv::LINE_AA, kShift);
      cv::line(image, fixedPoint(centre + cv::Point2d(-r, r)),
               fixedPoint(centre + cv::Point2d(r, -r)), colour, 2, cv::LINE_AA, kShift);
      return;
  }
}

// A dashed stroke along a pixel path; the dash pattern runs on across the vertices.
void dashedPath(cv::Mat& image, const std::vector<cv::Point2d>& points, const LineStyle& style) {
  const double on = 8.0 + 2.0 * style.thickness, off = 6.0;
  bool drawing = true;
  double remaining = on;
  for (size_t i = 1; i < points.size(); ++i) {
    const cv::Point2d a = points[i - 1], b = points[i];
    const double length = std::hypot(b.x - a.x, b.y - a.y);
    if (!(length > 0)) continue;
    const cv::Point2d direction = (b - a) / length;
    double position = 0.0;
    while (position < length) {
      const double step = std::min(remaining, length - position);
      if (drawing) {
        cv::line(image, fixedPoint(a + direction * position),
                 fixedPoint(a + direction * (position + step)), style.colour, style.thickness,
                 cv::LINE_AA, kShift);
      }
      position += step;
      remaining -= step;
      if (remaining <= 1e-9) {
        drawing = !drawing;
        remaining = drawing ? on : off;
      }
    }
  }
}

void strokePath(cv::Mat& image, const std::vector<cv::Point2d>& points, const LineStyle& style) {
  if (points.empty()) return;
  if (points.size() == 1) {
    drawMarker(image, points.front(), Marker::kCircle, style.colour,
               std::max(2, style.thickness + 1));
    return;
  }
  if (style.dashed) {
    dashedPath(image, points, style);
    return;
  }
  std::vector<cv::Point> fixed;
  fixed.reserve(points.size());
  for (const auto& p : points) fixed.push_back(fixedPoint(p));
  cv::polylines(image, fixed, false, style.colour, style.thickness, cv::LINE_AA, kShift);
}

cv::Scalar blend(const cv::Scalar& colour, double alpha) {
  cv::Scalar out;
  for (int c = 0; c < 3; ++c) out[c] = 255.0 * (1.0 - alpha) + colour[c] * alpha;
  return out;
}

}  // namespace

void Range::include(double value) {
  if (!finite(value)) return;
  if (empty()) {
    lo = hi = value;
  } else {
    lo = std::min(lo, value);
    hi = std::max(hi, value);
  }
}

void Range::include(const std::vector<double>& values) {
  for (double v : values) include(v);
}

void Range::include(const Range& other) {
  if (other.empty()) return;
  include(other.lo);
  include(other.hi);
}

Range Range::usable(double margin, ZeroEdge zero) const {
  if (empty()) return {0.0, 1.0};
  Range r = *this;
  const double scale = std::max({1.0, std::abs(lo), std::abs(hi)});
  if (hi - lo <= 1e-12 * scale) {
    const double half = lo != 0.0 ? 0.1 * std::abs(lo) : 1.0;
    r.lo = lo - half;
    r.hi = hi + half;
  }
  const double pad = (r.hi - r.lo) * margin;
  if (zero == ZeroEdge::kPad || r.lo != 0.0) r.lo -= pad;
  if (zero == ZeroEdge::kPad || r.hi != 0.0) r.hi += pad;
  return r;
}

double niceStep(double span, int target_count) {
  const double raw = span / std::max(1, target_count);
  if (!(raw > 0) || !finite(raw)) return 1.0;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / magnitude;
  const double nice = f < 1.5 ? 1.0 : f < 3.0 ? 2.0 : f < 7.0 ? 5.0 : 10.0;
  return nice * magnitude;
}

Ticks niceTicks(double lo, double hi, int target_count) {
  Ticks ticks;
  ticks.step = niceStep(hi - lo, target_count);
  ticks.decimals = std::clamp(static_cast<int>(std::ceil(-std::log10(ticks.step) - 1e-9)), 0, 9);
  const double first = std::ceil(lo / ticks.step - 1e-9);
  for (int k = 0; k < 200; ++k) {
    const double v = (first + k) * ticks.step;
    if (v > hi + ticks.step * 1e-9) break;
    ticks.values.push_back(std::abs(v) < ticks.step * 1e-9 ? 0.0 : v);
  }
  return ticks;
}

std::string formatTick(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  std::string text = buffer;
  if (text.size() > 1 && text[0] == '-' && text.find_first_not_of("-0.") == std::string::npos) {
    text.erase(0, 1);
  }
  return text;
}

int textWidth(const std::string& text, double scale, int thickness) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, scale, thickness, &baseline).width;
}

void drawText(cv::Mat& image, const std::string& text, cv::Point anchor, double scale,
              const cv::Scalar& colour, int thickness, HAlign h, VAlign v) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, thickness, &baseline);
  cv::Point origin = anchor;
  if (h == HAlign::kCentre) origin.x -= size.width / 2;
  if (h == HAlign::kRight) origin.x -= size.width;
  if (v == VAlign::kTop) origin.y += size.height;
  if (v == VAlign::kMiddle) origin.y += size.height / 2;
  if (v == VAlign::kBottom) origin.y -= baseline;
  cv::putText(image, text, origin, kFont, scale, colour, thickness, cv::LINE_AA);
}

void drawVerticalText(cv::Mat& image, const std::string& text, cv::Point centre, double scale,
                      const cv::Scalar& colour, int thickness) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, thickness, &baseline);
  cv::Mat flat(size.height + baseline + 6, size.width + 6, image.type(), colour::kWhite);
  cv::putText(flat, text, {3, size.height + 3}, kFont, scale, colour, thickness, cv::LINE_AA);
  cv::Mat turned;
  cv::rotate(flat, turned, cv::ROTATE_90_COUNTERCLOCKWISE);
  const cv::Rect target(centre.x - turned.cols / 2, centre.y - turned.rows / 2, turned.cols,
                        turned.rows);
  const cv::Rect visible = target & cv::Rect(0, 0, image.cols, image.rows);
  if (visible.empty()) return;
  cv::Mat destination = image(visible);
  const cv::Mat source = turned(visible - target.tl());
  cv::min(destination, source, destination);
}

Figure::Figure(int width, int height) : image_(height, width, CV_8UC3, colour::kWhite) {}

int Figure::drawTitle(const std::string& title, const std::string& subtitle) {
  drawText(image_, title, {width() / 2, 12}, 0.72, colour::kText, 2, HAlign::kCentre, VAlign::kTop);
  if (subtitle.empty()) return 44;
  drawText(image_, subtitle, {width() / 2, 44}, 0.47, cv::Scalar(90, 90, 90), 1, HAlign::kCentre,
           VAlign::kTop);
  return 66;
}

int Figure::drawLegend(const std::vector<LegendEntry>& entries, int top) {
  constexpr double kScale = 0.47;
  constexpr int kSwatch = 34, kGap = 7, kSpacing = 24, kRowHeight = 24;
  auto entryWidth = [&](const LegendEntry& e) {
    const int swatch = e.kind == LegendEntry::Kind::kText ? 0 : kSwatch + kGap;
    return swatch + textWidth(e.label, kScale);
  };
  // Greedy rows within the width.
  std::vector<std::vector<const LegendEntry*>> rows(1);
  int row_width = 0;
  const int max_width = width() - 60;
  for (const auto& e : entries) {
    const int w = entryWidth(e) + (rows.back().empty() ? 0 : kSpacing);
    if (!rows.back().empty() && row_width + w > max_width) {
      rows.emplace_back();
      row_width = 0;
    }
    row_width += rows.back().empty() ? entryWidth(e) : w;
    rows.back().push_back(&e);
  }
  int y = top;
  for (const auto& row : rows) {
    if (row.empty()) continue;
    int total = 0;
    for (const auto* e : row) total += entryWidth(*e);
    total += kSpacing * static_cast<int>(row.size() - 1);
    int x = (width() - total) / 2;
    const int mid = y + kRowHeight / 2;
    for (const auto* e : row) {
      switch (e->kind) {
        case LegendEntry::Kind::kLine:
          strokePath(image_, {cv::Point2d(x, mid), cv::Point2d(x + kSwatch, mid)}, e->style);
          break;
        case LegendEntry::Kind::kBand:
          cv::rectangle(image_, cv::Rect(x, mid - 8, kSwatch, 16), blend(e->fill, e->band_alpha),
                        cv::FILLED);
          break;
        case LegendEntry::Kind::kMarker:
          drawMarker(image_, cv::Point2d(x + kSwatch / 2.0, mid), e->marker, e->style.colour, 5);
          break;
        case LegendEntry::Kind::kBox: {
          const cv::Rect box(x + 7, mid - 8, kSwatch - 14, 16);
          cv::rectangle(image_, box, e->fill, cv::FILLED);
          cv::rectangle(image_, box, e->style.colour, 1);
          cv::line(image_, {box.x, mid}, {box.x + box.width - 1, mid}, e->style.colour, 2);
          cv::line(image_, {x + kSwatch / 2, mid - 12}, {x + kSwatch / 2, mid - 8}, e->style.colour,
                   1);
          cv::line(image_, {x + kSwatch / 2, mid + 8}, {x + kSwatch / 2, mid + 12}, e->style.colour,
                   1);
          break;
        }
        case LegendEntry::Kind::kText:
          break;
      }
      const int text_x = e->kind == LegendEntry::Kind::kText ? x : x + kSwatch + kGap;
      const cv::Scalar text_colour =
          e->kind == LegendEntry::Kind::kText ? cv::Scalar(90, 90, 90) : colour::kText;
      drawText(image_, e->label, {text_x, mid}, kScale, text_colour, 1, HAlign::kLeft,
               VAlign::kMiddle);
      x += entryWidth(*e) + kSpacing;
    }
    y += kRowHeight;
  }
  return y + 4;
}

double quantileOfSorted(const std::vector<double>& sorted, double fraction) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double position = std::clamp(fraction, 0.0, 1.0) * static_cast<double>(sorted.size() - 1);
  const size_t below = static_cast<size_t>(std::floor(position));
  const size_t above = std::min(below + 1, sorted.size() - 1);
  const double w = position - static_cast<double>(below);
  return sorted[below] * (1.0 - w) + sorted[above] * w;
}

BoxStats boxStats(std::vector<double> values) {
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !finite(v); }),
               values.end());
  BoxStats stats;
  stats.count = static_cast<int>(values.size());
  if (values.empty()) return stats;
  std::sort(values.begin(), values.end());
  stats.p5 = quantileOfSorted(values, 0.05);
  stats.q1 = quantileOfSorted(values, 0.25);
  stats.median = quantileOfSorted(values, 0.5);
  stats.q3 = quantileOfSorted(values, 0.75);
  stats.p95 = quantileOfSorted(values, 0.95);
  stats.max = values.back();
  return stats;
}

ChartAxes::ChartAxes(Figure& figure, const cv::Rect& area, std::string title)
    : ChartAxes(figure, area, std::move(title), Margins()) {}

ChartAxes::ChartAxes(Figure& figure, const cv::Rect& area, std::string title,
                     const Margins& margins)
    : figure_(figure), area_(area), title_(std::move(title)) {
  plot_ = cv::Rect(area.x + margins.left, area.y + margins.top,
                   std::max(10, area.width - margins.left - margins.right),
                   std::max(10, area.height - margins.top - margins.bottom));
  plot_ &= cv::Rect(0, 0, figure.width(), figure.height());
}

void ChartAxes::setX(const Range& range, bool snap, double margin, ZeroEdge zero) {
  x_ = range.usable(margin, zero);
  if (snap) {
    const double step = niceStep(x_.hi - x_.lo, std::max(2, plot_.width / 110));
    x_.lo = std::floor(x_.lo / step + 1e-9) * step;
    x_.hi = std::ceil(x_.hi / step - 1e-9) * step;
  }
}

void ChartAxes::setY(const Range& range, bool snap, double margin, ZeroEdge zero) {
  y_ = range.usable(margin, zero);
  if (snap) {
    const double step = niceStep(y_.hi - y_.lo, std::max(2, plot_.height / 55));
    y_.lo = std::floor(y_.lo / step + 1e-9) * step;
    y_.hi = std::ceil(y_.hi / step - 1e-9) * step;
  }
}

void ChartAxes::equalAspect() {
  const double x_scale = (plot_.width - 1) / (x_.hi - x_.lo);
  const double y_scale = (plot_.height - 1) / (y_.hi - y_.lo);
  if (x_scale < y_scale) {
    const double half = 0.5 * (plot_.height - 1) / x_scale, mid = 0.5 * (y_.lo + y_.hi);
    y_ = {mid - half, mid + half};
  } else {
    const double half = 0.5 * (plot_.width - 1) / y_scale, mid = 0.5 * (x_.lo + x_.hi);
    x_ = {mid - half, mid + half};
  }
}

void ChartAxes::setXCategories(std::vector<std::pair<double, std::string>> categories) {
  x_categories_ = std::move(categories);
}

void ChartAxes::setXGroups(std::vector<std::pair<double, std::string>> groups) {
  x_groups_ = std::move(groups);
}

void ChartAxes::setSecondaryY(double factor, std::string label) {
  secondary_factor_ = factor;
  secondary_label_ = std::move(label);
}

cv::Point2d ChartAxes::toPixel(double x, double y) const {
  return {(x - x_.lo) / (x_.hi - x_.lo) * (plot_.width - 1),
          (plot_.height - 1) - (y - y_.lo) / (y_.hi - y_.lo) * (plot_.height - 1)};
}

void ChartAxes::drawFrame() {
  cv::Mat& image = figure_.image();
  cv::rectangle(image, plot_, colour::kWhite, cv::FILLED);
  cv::Mat plot = plotImage();
  const int bottom = plot_.y + plot_.height;
  // Vertical grid and x tick labels.
  if (x_categories_.empty()) {
    const Ticks ticks = niceTicks(x_.lo, x_.hi, std::max(2, plot_.width / 110));
    for (double v : ticks.values) {
      const int px = static_cast<int>(std::lround(toPixel(v, 0).x));
      cv::line(plot, {px, 0}, {px, plot_.height - 1}, kGrid, 1);
      cv::line(image, {plot_.x + px, bottom}, {plot_.x + px, bottom + 5}, kFrame, 1);
      drawText(image, formatTick(v, ticks.decimals), {plot_.x + px, bottom + 9}, kTickScale,
               colour::kText, 1, HAlign::kCentre, VAlign::kTop);
    }
  } else {
    for (const auto& [v, label] : x_categories_) {
      const int px = static_cast<int>(std::lround(toPixel(v, 0).x));
      cv::line(image, {plot_.x + px, bottom}, {plot_.x + px, bottom + 5}, kFrame, 1);
      drawText(image, label, {plot_.x + px, bottom + 9}, 0.42, colour::kText, 1, HAlign::kCentre,
               VAlign::kTop);
    }
    for (const auto& [v, label] : x_groups_) {
      const int px = static_cast<int>(std::lround(toPixel(v, 0).x));
      drawText(image, label, {plot_.x + px, bottom + 29}, 0.5, colour::kText, 1, HAlign::kCentre,
               VAlign::kTop);
    }
  }
  // Horizontal grid and y tick labels.
  const Ticks y_ticks = niceTicks(y_.lo, y_.hi, std::max(2, plot_.height / 55));
  for (double v : y_ticks.values) {
    const int py = static_cast<int>(std::lround(toPixel(0, v).y));
    cv::line(plot, {0, py}, {plot_.width - 1, py}, kGrid, 1);
    cv::line(image, {plot_.x - 6, plot_.y + py}, {plot_.x - 1, plot_.y + py}, kFrame, 1);
    drawText(image, formatTick(v, y_ticks.decimals), {plot_.x - 9, plot_.y + py}, kTickScale,
             colour::kText, 1, HAlign::kRight, VAlign::kMiddle);
  }
  if (y_.lo < 0 && y_.hi > 0 && x_categories_.empty()) {
    const int py = static_cast<int>(std::lround(toPixel(0, 0).y));
    cv::line(plot, {0, py}, {plot_.width - 1, py}, kZeroLine, 1);
  }
  if (secondary_factor_ > 0) {
    const Ticks ticks =
        niceTicks(y_.lo * secondary_factor_, y_.hi * secondary_factor_, plot_.height / 55);
    const int right = plot_.x + plot_.width;
    for (double v : ticks.values) {
      const int py = static_cast<int>(std::lround(toPixel(0, v / secondary_factor_).y));
      cv::line(image, {right, plot_.y + py}, {right + 5, plot_.y + py}, kFrame, 1);
      drawText(image, formatTick(v, ticks.decimals), {right + 9, plot_.y + py}, kTickScale,
               colour::kText, 1, HAlign::kLeft, VAlign::kMiddle);
    }
    drawVerticalText(image, secondary_label_,
                     {area_.x + area_.width - 14, plot_.y + plot_.height / 2}, kLabelScale,
                     colour::kText);
  }
  cv::rectangle(image, cv::Rect(plot_.x - 1, plot_.y - 1, plot_.width + 2, plot_.height + 2),
                kFrame, 1);
  if (!x_label_.empty()) {
    drawText(image, x_label_, {plot_.x + plot_.width / 2, area_.y + area_.height - 6}, kLabelScale,
             colour::kText, 1, HAlign::kCentre, VAlign::kBottom);
  }
  if (!y_label_.empty()) {
    drawVerticalText(image, y_label_, {area_.x + 12, plot_.y + plot_.height / 2}, kLabelScale,
                     colour::kText);
  }
  if (!title_.empty()) {
    drawText(image, title_, {plot_.x, plot_.y - 9}, kPanelTitleScale, colour::kText, 1,
             HAlign::kLeft, VAlign::kBottom);
  }
}

void ChartAxes::polyline(const std::vector<cv::Point2d>& points, const LineStyle& style) {
  cv::Mat plot = plotImage();
  strokePath(plot, points, style);
}

void ChartAxes::line(const std::vector<double>& x, const std::vector<double>& y,
                     const LineStyle& style) {
  std::vector<cv::Point2d> run;
  const size_t n = std::min(x.size(), y.size());
  run.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    if (finite(x[i]) && finite(y[i])) {
      run.push_back(toPixel(x[i], y[i]));
    } else {
      polyline(run, style);
      run.clear();
    }
  }
  polyline(run, style);
}

void ChartAxes::markers(const std::vector<double>& x, const std::vector<double>& y, Marker marker,
                        const cv::Scalar& colour, int radius_px) {
  cv::Mat plot = plotImage();
  const size_t n = std::min(x.size(), y.size());
  for (size_t i = 0; i < n; ++i) {
    if (finite(x[i]) && finite(y[i]))
      drawMarker(plot, toPixel(x[i], y[i]), marker, colour, radius_px);
  }
}

void ChartAxes::xBand(double x0, double x1, const cv::Scalar& colour, double alpha) {
  if (!finite(x0) || !finite(x1)) return;
  double a = toPixel(std::min(x0, x1), 0).x, b = toPixel(std::max(x0, x1), 0).x;
  a = std::clamp(a, 0.0, plot_.width - 1.0);
  b = std::clamp(b, 0.0, plot_.width - 1.0);
  const int left = static_cast<int>(std::floor(a));
  const int right = std::max(left + 1, static_cast<int>(std::ceil(b)));
  const cv::Rect band =
      cv::Rect(left, 0, right - left, plot_.height) & cv::Rect(0, 0, plot_.width, plot_.height);
  if (band.empty()) return;
  cv::Mat plot = plotImage();
  cv::Mat region = plot(band);
  cv::addWeighted(region, 1.0 - alpha, cv::Mat(region.size(), region.type(), colour), alpha, 0.0,
                  region);
}

void ChartAxes::xStrip(double x0, double x1, const cv::Scalar& colour, int height_px) {
  if (!finite(x0) || !finite(x1)) return;
  const double a = std::clamp(toPixel(std::min(x0, x1), 0).x, -1.0, plot_.width + 1.0);
  const double b = std::clamp(toPixel(std::max(x0, x1), 0).x, -1.0, plot_.width + 1.0);
  const double mid = 0.5 * (a + b), half = std::max(1.5, 0.5 * (b - a));
  const cv::Rect strip =
      cv::Rect(static_cast<int>(std::floor(mid - half)), plot_.height - height_px,
               static_cast<int>(std::ceil(2 * half)), height_px) &
      cv::Rect(0, 0, plot_.width, plot_.height);
  if (strip.empty()) return;
  cv::Mat plot = plotImage();
  cv::rectangle(plot, strip, colour, cv::FILLED);
}

void ChartAxes::hLine(double y, const LineStyle& style, const std::string& label) {
  if (!finite(y)) return;
  const double py = toPixel(0, y).y;
  polyline({cv::Point2d(0, py), cv::Point2d(plot_.width - 1, py)}, style);
  if (!label.empty()) {
    cv::Mat plot = plotImage();
    drawText(plot, label, {plot_.width - 6, static_cast<int>(std::lround(py)) - 5}, 0.42,
             style.colour, 1, HAlign::kRight, VAlign::kBottom);
  }
}

void ChartAxes::vLine(double x, const LineStyle& style) {
  if (!finite(x)) return;
  const double px = toPixel(x, 0).x;
  polyline({cv::Point2d(px, 0), cv::Point2d(px, plot_.height - 1)}, style);
}

void ChartAxes::box(double x, double half_width, const BoxStats& stats, const cv::Scalar& edge,
                    const cv::Scalar& fill) {
  if (stats.count == 0) return;
  cv::Mat plot = plotImage();
  const double cx = toPixel(x, 0).x;
  const double hw = half_width * (plot_.width - 1) / (x_.hi - x_.lo);
  auto py = [&](double v) { return toPixel(0, v).y; };
  auto segment = [&](cv::Point2d a, cv::Point2d b, int thickness) {
    cv::line(plot, fixedPoint(a), fixedPoint(b), edge, thickness, cv::LINE_AA, kShift);
  };
  segment({cx, py(stats.p5)}, {cx, py(stats.q1)}, 1);
  segment({cx, py(stats.q3)}, {cx, py(stats.p95)}, 1);
  segment({cx - 0.5 * hw, py(stats.p5)}, {cx + 0.5 * hw, py(stats.p5)}, 1);
  segment({cx - 0.5 * hw, py(stats.p95)}, {cx + 0.5 * hw, py(stats.p95)}, 1);
  const cv::Point top_left(static_cast<int>(std::lround(cx - hw)),
                           static_cast<int>(std::lround(py(stats.q3))));
  const cv::Point bottom_right(static_cast<int>(std::lround(cx + hw)),
                               static_cast<int>(std::lround(py(stats.q1))));
  cv::rectangle(plot, top_left, bottom_right, fill, cv::FILLED);
  cv::rectangle(plot, top_left, bottom_right, edge, 1);
  segment({cx - hw, py(stats.median)}, {cx + hw, py(stats.median)}, 2);
  drawMarker(plot, {cx, py(stats.max)}, Marker::kCross, edge, 4);
}

void ChartAxes::bars(const std::vector<double>& edges, const std::vector<double>& counts,
                     const cv::Scalar& fill, bool horizontal) {
  cv::Mat plot = plotImage();
  for (size_t i = 0; i + 1 < edges.size() && i < counts.size(); ++i) {
    if (!(counts[i] > 0)) continue;
    const cv::Point2d a = horizontal ? toPixel(0, edges[i]) : toPixel(edges[i], 0);
    const cv::Point2d b =
        horizontal ? toPixel(counts[i], edges[i + 1]) : toPixel(edges[i + 1], counts[i]);
    const cv::Point p0(static_cast<int>(std::lround(std::clamp(std::min(a.x, b.x), -1e5, 1e5))),
                       static_cast<int>(std::lround(std::clamp(std::min(a.y, b.y), -1e5, 1e5))));
    const cv::Point p1(static_cast<int>(std::lround(std::clamp(std::max(a.x, b.x), -1e5, 1e5))),
                       static_cast<int>(std::lround(std::clamp(std::max(a.y, b.y), -1e5, 1e5))));
    cv::rectangle(plot, p0, p1, fill, cv::FILLED);
    cv::rectangle(plot, p0, p1, blend(fill, 0.6), 1);
  }
}

void ChartAxes::text(double x, double y, const std::string& text, const cv::Scalar& colour,
                     HAlign h, VAlign v, double scale) {
  if (!finite(x) || !finite(y)) return;
  cv::Mat plot = plotImage();
  const cv::Point2d p = toPixel(x, y);
  drawText(plot, text,
           {static_cast<int>(std::lround(std::clamp(p.x, -1e5, 1e5))),
            static_cast<int>(std::lround(std::clamp(p.y, -1e5, 1e5)))},
           scale, colour, 1, h, v);
}

void ChartAxes::note(const std::string& text, const cv::Scalar& colour, int line) {
  cv::Mat plot = plotImage();
  constexpr double kScale = 0.42;
  const int y = 8 + 20 * line;
  const int width = textWidth(text, kScale);
  cv::rectangle(plot, cv::Rect(4, y - 2, width + 8, 18), colour::kWhite, cv::FILLED);
  drawText(plot, text, {8, y}, kScale, colour, 1, HAlign::kLeft, VAlign::kTop);
}

}  // namespace ferroclimb::chart
