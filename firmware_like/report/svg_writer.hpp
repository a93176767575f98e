// A small SVG writer for the run report's plots (no plotting dependency).
//
// Two levels:
//  - SvgWriter: document begin/end, rect, line, circle, markers, polyline, text, groups,
//    clip regions, written straight to a FILE* in pixel coordinates (y down, as SVG).
//  - Axes: a data-to-pixel mapping inside a panel with ticks, labels, grid, legend and
//    optional equal aspect; XYSeries and WriteXYPlot build a complete line/marker plot.
//
// Runs after the real-time loop (it writes files), so it may use stdio buffers; it does
// not allocate otherwise. Non-finite data never reaches the file: a non-finite point
// splits a polyline, a non-finite rect/line/circle/marker/text position is dropped, and
// both are counted (SvgWriter::dropped()).
#pragma once

#include <cstddef>
#include <cstdio>

#include "common/status.hpp"

namespace swba::report {

// Colours as SVG "#rrggbb" strings (static storage).
namespace color {
inline constexpr const char* kBlack = "#000000";
inline constexpr const char* kGrey = "#7f7f7f";
inline constexpr const char* kLightGrey = "#e5e5e5";
inline constexpr const char* kWhite = "#ffffff";
inline constexpr const char* kBlue = "#1f77b4";
inline constexpr const char* kOrange = "#ff7f0e";
inline constexpr const char* kGreen = "#2ca02c";
inline constexpr const char* kRed = "#d62728";
inline constexpr const char* kPurple = "#9467bd";
inline constexpr const char* kBrown = "#8c564b";
inline constexpr const char* kPink = "#e377c2";
inline constexpr const char* kOlive = "#bcbd22";
inline constexpr const char* kCyan = "#17becf";
// The i-th colour of a 10-colour qualitative palette (wraps around).
const char* Palette(std::size_t i) noexcept;
}  // namespace color

struct Style {
  const char* stroke = color::kBlack;  // null or "none": no outline
  const char* fill = "none";           // null or "none": not filled
  double stroke_width = 1.0;           // [px]
  double opacity = 1.0;                // [0, 1]
  const char* dash = nullptr;          // stroke-dasharray, e.g. "6 4"; null: solid
};

enum class TextAnchor { kStart, kMiddle, kEnd };
enum class MarkerShape { kCircle, kSquare, kCross, kTriangle };

struct TextStyle {
  double size_px = 12.0;
  TextAnchor anchor = TextAnchor::kStart;
  const char* fill = color::kBlack;
  double rotate_deg = 0.0;  // about the anchor point (e.g. -90 for a y-axis label)
  bool bold = false;
};

// Pixel rectangle (x, y of the top-left corner).
struct PixelRect {
  double x = 0.0, y = 0.0, width = 0.0, height = 0.0;  // [px]
};

class SvgWriter {
 public:
  SvgWriter() noexcept = default;
  SvgWriter(const SvgWriter&) = delete;
  SvgWriter& operator=(const SvgWriter&) = delete;

  // Starts a document of width x height px on f (not owned; must stay open until End).
  Status Begin(std::FILE* f, double width_px, double height_px) noexcept;
  // Closes open groups and the document, flushes; returns the first write error seen.
  Status End() noexcept;

  void Rect(double x, double y, double w, double h, const Style& s) noexcept;
  void Line(double x1, double y1, double x2, double y2, const Style& s) noexcept;
  void Circle(double cx, double cy, double r, const Style& s) noexcept;
  // A marker of `size_px` (diameter / side) centred at (x, y).
  void Marker(MarkerShape shape, double x, double y, double size_px, const Style& s) noexcept;
  // Pixel coordinates x[i], y[i]; runs of finite points become <polyline> elements
  // (a run of one point is drawn as nothing). `css_class` (may be null) is written as the
  // class attribute of every element, so tests and stylesheets can find a series.
  void Polyline(const double* x, const double* y, std::size_t n, const Style& s,
                const char* css_class = nullptr) noexcept;
  // The same, streamed point by point (no buffer needed for mapped data):
  // PolylineBegin, any number of PolylinePoint (non-finite ones split), PolylineEnd.
  void PolylineBegin(const Style& s, const char* css_class = nullptr) noexcept;
  void PolylinePoint(double x, double y) noexcept;
  void PolylineEnd() noexcept;
  // XML-escaped text.
  void Text(double x, double y, const char* text, const TextStyle& s) noexcept;
  void Comment(const char* text) noexcept;

  // <g transform="translate(dx,dy)">; nest up to kMaxDepth.
  void BeginGroup(double dx, double dy) noexcept;
  // A group whose content is clipped to the rectangle (pixel coordinates of the group).
  void BeginClippedGroup(const PixelRect& clip) noexcept;
  void EndGroup() noexcept;

  bool ok() const noexcept { return f_ != nullptr && !failed_; }
  int depth() const noexcept { return depth_; }
  // Points / elements that were not written because a coordinate was not finite.
  std::size_t dropped() const noexcept { return dropped_; }
  std::FILE* file() const noexcept { return f_; }

  static constexpr int kMaxDepth = 32;

 private:
  void Raw(const char* s) noexcept;
  void Num(double v) noexcept;  // a finite coordinate, 2 decimals, no "-0"
  void Attr(const char* name, double v) noexcept;
  void StyleAttrs(const Style& s) noexcept;
  void Escaped(const char* s) noexcept;
  void Check(int rc) noexcept;

  void OpenPolylineElement() noexcept;

  std::FILE* f_ = nullptr;
  // Streaming polyline state: the style is copied, the first point of a run is held
  // until a second one shows the run is worth an element.
  Style poly_style_;
  const char* poly_class_ = nullptr;
  bool poly_active_ = false;
  bool poly_open_ = false;
  bool poly_have_first_ = false;
  double poly_first_x_ = 0.0, poly_first_y_ = 0.0;
  int depth_ = 0;
  int next_clip_id_ = 0;
  bool failed_ = false;
  std::size_t dropped_ = 0;
};

// ---- Axes and plots ----

struct Range {
  double lo = 0.0, hi = 0.0;
  bool valid() const noexcept;  // finite and lo < hi
};
// Extends r (invalid r = empty) by the finite values v[0..n); non-finite values are ignored.
Range IncludeValues(Range r, const double* v, std::size_t n) noexcept;
// A usable range for auto-scaling: an empty range becomes [0, 1], a single value v becomes
// [v - h, v + h] with h = max(0.05 |v|, 0.5), then `pad_fraction` of the span is added at
// both ends.
Range AutoRange(Range r, double pad_fraction) noexcept;

// "Nice" tick positions (1, 2, 5 x 10^k steps) covering r with about `target` ticks.
struct Ticks {
  double first = 0.0;  // first tick >= r.lo
  double step = 1.0;
  int count = 0;
  int decimals = 0;    // digits after the point that show the step exactly
};
Ticks NiceTicks(Range r, int target) noexcept;

enum class SeriesStyle { kLine, kMarkers, kLineAndMarkers };

struct XYSeries {
  const double* x = nullptr;  // data coordinates
  const double* y = nullptr;
  std::size_t n = 0;
  const char* label = nullptr;  // legend text; null: not in the legend
  const char* color = color::kBlue;
  SeriesStyle style = SeriesStyle::kLine;
  double line_width = 1.5;    // [px]
  double marker_size = 5.0;   // [px]
  MarkerShape marker = MarkerShape::kCircle;
  const char* dash = nullptr;
  const char* css_class = nullptr;  // class attribute of the series' elements
};

// A vertical (x = value) or horizontal (y = value) reference line across the plot area.
struct RefLine {
  bool vertical = true;
  double value = 0.0;  // data coordinate
  const char* label = nullptr;
  const char* color = color::kRed;
  const char* dash = "6 4";
};

struct AxesOptions {
  const char* title = nullptr;
  const char* x_label = nullptr;
  const char* y_label = nullptr;
  bool equal_aspect = false;  // same px per unit on both axes (trajectory top views)
  bool grid = true;
  int x_ticks = 8;  // target tick counts
  int y_ticks = 6;
  // Margins inside the panel for title, tick labels and axis labels [px].
  double margin_left = 70.0, margin_right = 16.0, margin_top = 30.0, margin_bottom = 46.0;
};

class Axes {
 public:
  // Maps ranges x, y (must be valid) into the plot area of `panel` (the panel minus the
  // margins). With equal_aspect the smaller range is widened about its centre.
  Axes(SvgWriter* w, const PixelRect& panel, Range x, Range y, const AxesOptions& opt) noexcept;

  double X(double x) const noexcept;  // data -> px
  double Y(double y) const noexcept;
  Range x_range() const noexcept { return x_; }
  Range y_range() const noexcept { return y_; }
  const PixelRect& area() const noexcept { return area_; }

  // Background, grid, frame, ticks with labels, axis labels and title.
  void DrawFrame() noexcept;
  // Draws a series clipped to the plot area.
  void DrawSeries(const XYSeries& s) noexcept;
  void DrawRefLine(const RefLine& r) noexcept;
  // Text at a data position (clipped only by the document).
  void Annotate(double x, double y, const char* text, const TextStyle& s) noexcept;
  // A legend box in the top-right corner of the plot area for the series with a label.
  void DrawLegend(const XYSeries* series, std::size_t n) noexcept;

 private:
  SvgWriter* w_;
  PixelRect area_;
  Range x_, y_;
  AxesOptions opt_;
};

struct XYPlotConfig {
  AxesOptions axes;
  double width_px = 720.0;
  double height_px = 440.0;
  Range x_range;  // invalid (the default): automatic from the data (and the ref lines)
  Range y_range;
  double auto_pad_fraction = 0.04;
  const RefLine* ref_lines = nullptr;
  std::size_t n_ref_lines = 0;
  bool legend = true;
};

// Draws a complete XY plot into `panel` of an open document (for multi-panel pages).
void DrawXYPlot(SvgWriter* w, const PixelRect& panel, const XYPlotConfig& cfg,
                const XYSeries* series, std::size_t n_series) noexcept;
// A document holding one XY plot. Series may be empty (n = 0): the axes are still drawn.
Status WriteXYPlot(std::FILE* f, const XYPlotConfig& cfg, const XYSeries* series,
                   std::size_t n_series) noexcept;
Status WriteXYPlot(const char* path, const XYPlotConfig& cfg, const XYSeries* series,
                   std::size_t n_series) noexcept;

}  // namespace swba::report
