#include "stress_chart.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "firmware_like/report/svg_writer.hpp"

namespace swba::stress {
namespace {

using report::PixelRect;
using report::Range;
using report::Style;
using report::SvgWriter;
using report::TextAnchor;
using report::TextStyle;

constexpr double kWidth = 980.0;
constexpr double kPanelHeight = 340.0;
constexpr double kLeft = 70.0, kRight = 20.0, kTop = 40.0, kBottom = 56.0;

const RunResult* Find(const std::vector<RunResult>& runs, const std::string& clip, const std::string& variant,
                      const std::string& mode) {
  for (const RunResult& r : runs) {
    if (r.clip == clip && r.variant == variant && r.mode == mode) return &r;
  }
  return nullptr;
}

// The y axis: grid lines and tick labels from 0 to hi.
void DrawYAxis(SvgWriter* w, const PixelRect& area, double hi) {
  const report::Ticks ticks = report::NiceTicks(Range{0.0, hi}, 6);
  Style grid;
  grid.stroke = report::color::kLightGrey;
  TextStyle label;
  label.size_px = 11.0;
  label.anchor = TextAnchor::kEnd;
  char buf[32];
  for (int i = 0; i < ticks.count; ++i) {
    const double v = ticks.first + ticks.step * i;
    const double y = area.y + area.height * (1.0 - v / hi);
    w->Line(area.x, y, area.x + area.width, y, grid);
    std::snprintf(buf, sizeof(buf), "%.*f", ticks.decimals, v);
    w->Text(area.x - 6.0, y + 4.0, buf, label);
  }
  TextStyle axis;
  axis.size_px = 12.0;
  axis.anchor = TextAnchor::kMiddle;
  axis.rotate_deg = -90.0;
  w->Text(area.x - 50.0, area.y + 0.5 * area.height, "drift [%]", axis);
}

void DrawPanel(SvgWriter* w, double top, const std::string& clip, const std::vector<Variant>& variants,
               const std::vector<std::string>& modes, const std::vector<RunResult>& runs) {
  const PixelRect area{kLeft, top + kTop, kWidth - kLeft - kRight, kPanelHeight - kTop - kBottom};
  double hi = 0.0;
  for (const RunResult& r : runs) {
    if (r.clip == clip && r.has_drift) hi = std::max(hi, r.drift);
  }
  hi = hi > 0.0 ? 1.12 * hi : 1.0;
  Style bg;
  bg.stroke = nullptr;
  bg.fill = report::color::kWhite;
  w->Rect(area.x, area.y, area.width, area.height, bg);
  DrawYAxis(w, area, hi);
  const double group = area.width / static_cast<double>(variants.size());
  const double bar = 0.8 * group / static_cast<double>(modes.size());
  TextStyle value;
  value.size_px = 9.0;
  value.anchor = TextAnchor::kMiddle;
  TextStyle name = value;
  name.size_px = 11.0;
  char buf[32];
  for (std::size_t v = 0; v < variants.size(); ++v) {
    const double x0 = area.x + group * static_cast<double>(v) + 0.1 * group;
    w->Text(area.x + group * (static_cast<double>(v) + 0.5), area.y + area.height + 16.0, variants[v].name.c_str(),
            name);
    for (std::size_t m = 0; m < modes.size(); ++m) {
      const RunResult* r = Find(runs, clip, variants[v].name, modes[m]);
      const double x = x0 + bar * static_cast<double>(m);
      Style fill;
      fill.stroke = nullptr;
      fill.fill = report::color::Palette(m);
      if (r == nullptr || !r->has_drift) {
        w->Text(x + 0.5 * bar, area.y + area.height - 4.0, "n/a", value);
        continue;
      }
      const double h = area.height * std::min(1.0, r->drift / hi);
      w->Rect(x, area.y + area.height - h, bar, h, fill);
      std::snprintf(buf, sizeof(buf), r->drift < 10.0 ? "%.2f" : "%.1f", r->drift);
      w->Text(x + 0.5 * bar, area.y + area.height - h - 3.0, buf, value);
    }
  }
  Style frame;
  frame.stroke = report::color::kBlack;
  w->Rect(area.x, area.y, area.width, area.height, frame);
  TextStyle title;
  title.size_px = 14.0;
  title.bold = true;
  title.anchor = TextAnchor::kMiddle;
  const std::string t = "KITTI-style drift per playback variant: " + clip;
  w->Text(area.x + 0.5 * area.width, top + 24.0, t.c_str(), title);
  // Legend: one swatch per mode, top right.
  TextStyle legend;
  legend.size_px = 11.0;
  for (std::size_t m = 0; m < modes.size(); ++m) {
    const double lx = area.x + area.width - 110.0, ly = area.y + 8.0 + 16.0 * static_cast<double>(m);
    Style swatch;
    swatch.stroke = nullptr;
    swatch.fill = report::color::Palette(m);
    w->Rect(lx, ly, 12.0, 10.0, swatch);
    w->Text(lx + 18.0, ly + 9.0, modes[m].c_str(), legend);
  }
}

}  // namespace

Status WriteDriftChart(const char* path, const std::vector<std::string>& clips, const std::vector<Variant>& variants,
                       const std::vector<std::string>& modes, const std::vector<RunResult>& runs) {
  std::FILE* f = std::fopen(path, "w");
  if (f == nullptr) return Status(StatusCode::kIoError, "cannot open the chart file");
  SvgWriter w;
  const std::size_t panels = std::max<std::size_t>(clips.size(), 1);
  Status s = w.Begin(f, kWidth, kPanelHeight * static_cast<double>(panels));
  if (s.ok()) {
    for (std::size_t c = 0; c < clips.size(); ++c) {
      DrawPanel(&w, kPanelHeight * static_cast<double>(c), clips[c], variants, modes, runs);
    }
    if (clips.empty()) {
      TextStyle t;
      t.anchor = TextAnchor::kMiddle;
      w.Text(0.5 * kWidth, 0.5 * kPanelHeight, "no clip found: nothing evaluated", t);
    }
    s = w.End();
  }
  std::fclose(f);
  return s;
}

}  // namespace swba::stress
