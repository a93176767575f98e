// The axes and plots of the report's SVGs, on SvgWriter's primitives (svg_writer.cpp):
// ranges padded around the data (IncludeValues, AutoRange), "nice" tick steps of 1, 2 or 5
// times a power of ten (NiceTicks), and Axes, the data-to-pixel mapping of one panel with
// its frame, grid, tick labels, series, reference lines and legend. DrawXYPlot puts one
// Axes on a panel; WriteXYPlot makes it a whole file.
#include "firmware_like/report/svg_writer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace swba::report {

namespace {
bool Finite(double a) noexcept { return std::isfinite(a); }
bool Finite(double a, double b) noexcept { return std::isfinite(a) && std::isfinite(b); }
}  // namespace

// ---- ranges and ticks ----

bool Range::valid() const noexcept { return Finite(lo, hi) && lo < hi; }

Range IncludeValues(Range r, const double* v, std::size_t n) noexcept {
  bool empty = !(Finite(r.lo, r.hi) && r.lo <= r.hi);
  if (v == nullptr) return r;
  for (std::size_t i = 0; i < n; ++i) {
    if (!Finite(v[i])) continue;
    if (empty) {
      r.lo = r.hi = v[i];
      empty = false;
    } else {
      r.lo = std::min(r.lo, v[i]);
      r.hi = std::max(r.hi, v[i]);
    }
  }
  return r;
}

Range AutoRange(Range r, double pad_fraction) noexcept {
  if (!(Finite(r.lo, r.hi) && r.lo <= r.hi)) return Range{0.0, 1.0};
  if (r.lo == r.hi) {
    const double h = std::max(0.05 * std::fabs(r.lo), 0.5);
    r.lo -= h;
    r.hi += h;
  }
  const double pad = (Finite(pad_fraction) && pad_fraction > 0.0) ? pad_fraction * (r.hi - r.lo) : 0.0;
  r.lo -= pad;
  r.hi += pad;
  if (!r.valid()) return Range{0.0, 1.0};  // overflowed spans
  return r;
}

Ticks NiceTicks(Range r, int target) noexcept {
  Ticks t;
  if (!r.valid()) return t;
  const double span = r.hi - r.lo;
  const double raw = span / static_cast<double>(std::max(target, 1));
  if (!(raw > 0.0) || !Finite(raw)) return t;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / mag;
  const double m = norm < 1.5 ? 1.0 : norm < 3.0 ? 2.0 : norm < 7.0 ? 5.0 : 10.0;
  t.step = m * mag;
  t.first = std::ceil(r.lo / t.step - 1e-9) * t.step;
  const double count = std::floor((r.hi - t.first) / t.step + 1e-9) + 1.0;
  t.count = static_cast<int>(std::clamp(count, 0.0, 100.0));
  const double dec = -std::floor(std::log10(t.step) + 1e-9);
  t.decimals = static_cast<int>(std::clamp(dec, 0.0, 12.0));
  return t;
}

namespace {
void FormatTick(double v, int decimals, char* buf, std::size_t size) noexcept {
  const double eps = 0.5 * std::pow(10.0, -decimals);
  if (std::fabs(v) < eps) v = 0.0;  // no "-0.0"
  std::snprintf(buf, size, "%.*f", decimals, v);
}
}  // namespace

// ---- Axes ----

Axes::Axes(SvgWriter* w, const PixelRect& panel, Range x, Range y, const AxesOptions& opt) noexcept
    : w_(w), x_(x.valid() ? x : Range{0.0, 1.0}), y_(y.valid() ? y : Range{0.0, 1.0}), opt_(opt) {
  area_.x = panel.x + opt.margin_left;
  area_.y = panel.y + opt.margin_top;
  area_.width = std::max(1.0, panel.width - opt.margin_left - opt.margin_right);
  area_.height = std::max(1.0, panel.height - opt.margin_top - opt.margin_bottom);
  if (opt.equal_aspect) {
    // Same scale s [px/unit] on both axes: the axis with more room is widened.
    const double sx = area_.width / (x_.hi - x_.lo);
    const double sy = area_.height / (y_.hi - y_.lo);
    const double s = std::min(sx, sy);
    const double cx = 0.5 * (x_.lo + x_.hi), cy = 0.5 * (y_.lo + y_.hi);
    const double hx = 0.5 * area_.width / s, hy = 0.5 * area_.height / s;
    const Range xe{cx - hx, cx + hx}, ye{cy - hy, cy + hy};
    if (xe.valid() && ye.valid()) {
      x_ = xe;
      y_ = ye;
    }
  }
}

double Axes::X(double x) const noexcept {
  return area_.x + (x - x_.lo) / (x_.hi - x_.lo) * area_.width;
}
double Axes::Y(double y) const noexcept {
  return area_.y + area_.height - (y - y_.lo) / (y_.hi - y_.lo) * area_.height;
}

void Axes::DrawFrame() noexcept {
  Style bg;
  bg.stroke = nullptr;
  bg.fill = color::kWhite;
  w_->Rect(area_.x, area_.y, area_.width, area_.height, bg);

  const Ticks tx = NiceTicks(x_, opt_.x_ticks);
  const Ticks ty = NiceTicks(y_, opt_.y_ticks);
  Style grid;
  grid.stroke = color::kLightGrey;
  grid.stroke_width = 1.0;
  Style tick;
  tick.stroke = color::kBlack;
  TextStyle label;
  label.size_px = 11.0;
  char buf[48];
  const double bottom = area_.y + area_.height;
  for (int i = 0; i < tx.count; ++i) {
    const double v = tx.first + tx.step * static_cast<double>(i);
    const double px = X(v);
    if (opt_.grid) w_->Line(px, area_.y, px, bottom, grid);
    w_->Line(px, bottom, px, bottom + 5.0, tick);
    FormatTick(v, tx.decimals, buf, sizeof(buf));
    label.anchor = TextAnchor::kMiddle;
    w_->Text(px, bottom + 17.0, buf, label);
  }
  for (int i = 0; i < ty.count; ++i) {
    const double v = ty.first + ty.step * static_cast<double>(i);
    const double py = Y(v);
    if (opt_.grid) w_->Line(area_.x, py, area_.x + area_.width, py, grid);
    w_->Line(area_.x - 5.0, py, area_.x, py, tick);
    FormatTick(v, ty.decimals, buf, sizeof(buf));
    label.anchor = TextAnchor::kEnd;
    w_->Text(area_.x - 8.0, py + 4.0, buf, label);
  }
  Style frame;
  frame.stroke = color::kBlack;
  w_->Rect(area_.x, area_.y, area_.width, area_.height, frame);

  TextStyle axis_label;
  axis_label.size_px = 12.0;
  axis_label.anchor = TextAnchor::kMiddle;
  if (opt_.x_label != nullptr) {
    w_->Text(area_.x + 0.5 * area_.width, bottom + 36.0, opt_.x_label, axis_label);
  }
  if (opt_.y_label != nullptr) {
    axis_label.rotate_deg = -90.0;
    w_->Text(area_.x - opt_.margin_left + 16.0, area_.y + 0.5 * area_.height, opt_.y_label,
             axis_label);
  }
  if (opt_.title != nullptr) {
    TextStyle title;
    title.size_px = 14.0;
    title.anchor = TextAnchor::kMiddle;
    title.bold = true;
    w_->Text(area_.x + 0.5 * area_.width, area_.y - 10.0, opt_.title, title);
  }
}

void Axes::DrawSeries(const XYSeries& s) noexcept {
  if (s.x == nullptr || s.y == nullptr || s.n == 0) return;
  w_->BeginClippedGroup(area_);
  if (s.style != SeriesStyle::kMarkers) {
    Style line;
    line.stroke = s.color;
    line.stroke_width = s.line_width;
    line.dash = s.dash;
    w_->PolylineBegin(line, s.css_class);
    for (std::size_t i = 0; i < s.n; ++i) w_->PolylinePoint(X(s.x[i]), Y(s.y[i]));
    w_->PolylineEnd();
  }
  if (s.style != SeriesStyle::kLine) {
    Style mark;
    mark.stroke = s.color;
    mark.fill = s.marker == MarkerShape::kCross ? "none" : s.color;
    mark.stroke_width = 1.0;
    for (std::size_t i = 0; i < s.n; ++i) w_->Marker(s.marker, X(s.x[i]), Y(s.y[i]), s.marker_size, mark);
  }
  w_->EndGroup();
}

void Axes::DrawRefLine(const RefLine& r) noexcept {
  if (!Finite(r.value)) return;
  Style s;
  s.stroke = r.color;
  s.stroke_width = 1.5;
  s.dash = r.dash;
  TextStyle t;
  t.size_px = 11.0;
  t.fill = r.color;
  if (r.vertical) {
    if (r.value < x_.lo || r.value > x_.hi) return;
    const double px = X(r.value);
    w_->Line(px, area_.y, px, area_.y + area_.height, s);
    if (r.label != nullptr) {
      t.rotate_deg = -90.0;
      t.anchor = TextAnchor::kEnd;
      w_->Text(px - 4.0, area_.y + 6.0, r.label, t);
    }
  } else {
    if (r.value < y_.lo || r.value > y_.hi) return;
    const double py = Y(r.value);
    w_->Line(area_.x, py, area_.x + area_.width, py, s);
    if (r.label != nullptr) {
      t.anchor = TextAnchor::kStart;
      w_->Text(area_.x + 6.0, py - 4.0, r.label, t);
    }
  }
}

void Axes::Annotate(double x, double y, const char* text, const TextStyle& s) noexcept {
  w_->Text(X(x), Y(y), text, s);
}

void Axes::DrawLegend(const XYSeries* series, std::size_t n) noexcept {
  if (series == nullptr) return;
  std::size_t entries = 0, longest = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (series[i].label == nullptr) continue;
    ++entries;
    longest = std::max(longest, std::strlen(series[i].label));
  }
  if (entries == 0) return;
  const double row = 17.0;
  // Text width estimated at 6.5 px per character of 11 px sans-serif.
  const double w = 42.0 + 6.5 * static_cast<double>(longest);
  const double h = 8.0 + row * static_cast<double>(entries);
  const double x0 = area_.x + area_.width - w - 8.0;
  const double y0 = area_.y + 8.0;
  Style box;
  box.stroke = color::kGrey;
  box.fill = color::kWhite;
  box.opacity = 0.9;
  w_->Rect(x0, y0, w, h, box);
  TextStyle t;
  t.size_px = 11.0;
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const XYSeries& s = series[i];
    if (s.label == nullptr) continue;
    const double cy = y0 + 4.0 + row * (static_cast<double>(k) + 0.5);
    if (s.style != SeriesStyle::kMarkers) {
      Style line;
      line.stroke = s.color;
      line.stroke_width = s.line_width;
      line.dash = s.dash;
      w_->Line(x0 + 6.0, cy, x0 + 30.0, cy, line);
    }
    if (s.style != SeriesStyle::kLine) {
      Style mark;
      mark.stroke = s.color;
      mark.fill = s.marker == MarkerShape::kCross ? "none" : s.color;
      w_->Marker(s.marker, x0 + 18.0, cy, s.marker_size, mark);
    }
    w_->Text(x0 + 36.0, cy + 4.0, s.label, t);
    ++k;
  }
}

// ---- XY plot ----

void DrawXYPlot(SvgWriter* w, const PixelRect& panel, const XYPlotConfig& cfg,
                const XYSeries* series, std::size_t n_series) noexcept {
  if (w == nullptr) return;
  if (series == nullptr) n_series = 0;
  Range x = cfg.x_range, y = cfg.y_range;
  if (!x.valid()) {
    Range r{1.0, 0.0};  // empty
    for (std::size_t i = 0; i < n_series; ++i) r = IncludeValues(r, series[i].x, series[i].n);
    for (std::size_t i = 0; cfg.ref_lines != nullptr && i < cfg.n_ref_lines; ++i) {
      if (cfg.ref_lines[i].vertical) r = IncludeValues(r, &cfg.ref_lines[i].value, 1);
    }
    x = AutoRange(r, cfg.auto_pad_fraction);
  }
  if (!y.valid()) {
    Range r{1.0, 0.0};
    for (std::size_t i = 0; i < n_series; ++i) r = IncludeValues(r, series[i].y, series[i].n);
    for (std::size_t i = 0; cfg.ref_lines != nullptr && i < cfg.n_ref_lines; ++i) {
      if (!cfg.ref_lines[i].vertical) r = IncludeValues(r, &cfg.ref_lines[i].value, 1);
    }
    y = AutoRange(r, cfg.auto_pad_fraction);
  }
  Axes axes(w, panel, x, y, cfg.axes);
  axes.DrawFrame();
  for (std::size_t i = 0; i < n_series; ++i) axes.DrawSeries(series[i]);
  for (std::size_t i = 0; cfg.ref_lines != nullptr && i < cfg.n_ref_lines; ++i) {
    axes.DrawRefLine(cfg.ref_lines[i]);
  }
  if (cfg.legend) axes.DrawLegend(series, n_series);
}

Status WriteXYPlot(std::FILE* f, const XYPlotConfig& cfg, const XYSeries* series,
                   std::size_t n_series) noexcept {
  SvgWriter w;
  SWBA_RETURN_IF_ERROR(w.Begin(f, cfg.width_px, cfg.height_px));
  DrawXYPlot(&w, PixelRect{0.0, 0.0, cfg.width_px, cfg.height_px}, cfg, series, n_series);
  return w.End();
}

Status WriteXYPlot(const char* path, const XYPlotConfig& cfg, const XYSeries* series,
                   std::size_t n_series) noexcept {
  if (path == nullptr) return Status(StatusCode::kInvalidArgument, "no SVG path given");
  std::FILE* f = std::fopen(path, "w");
  if (f == nullptr) return Status(StatusCode::kIoError, "cannot open the SVG file for writing");
  const Status st = WriteXYPlot(f, cfg, series, n_series);
  if (std::fclose(f) != 0 && st.ok()) {
    return Status(StatusCode::kIoError, "closing the SVG file failed");
  }
  return st;
}

}  // namespace swba::report