// A minimal log-log line plot written as SVG (host code, for the multigrid benchmark).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace swba::mg {

class SvgPlot {
 public:
  SvgPlot(std::string x_label, std::string y_label) : xl_(std::move(x_label)), yl_(std::move(y_label)) {}
  void AddSeries(const std::string& name, const std::vector<std::pair<double, double>>& pts) {
    series_.push_back({name, pts});
  }
  bool Write(const std::string& path) const {
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& s : series_)
      for (const auto& p : s.pts) {
        x0 = std::min(x0, p.first), x1 = std::max(x1, p.first);
        y0 = std::min(y0, p.second), y1 = std::max(y1, p.second);
      }
    if (x0 > x1) return false;
    const double lx0 = std::floor(std::log10(x0)), lx1 = std::ceil(std::log10(x1) + 1e-9);
    const double ly0 = std::floor(std::log10(y0)), ly1 = std::ceil(std::log10(y1) + 1e-9);
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (f == nullptr) return false;
    const double W = 640, H = 420, L = 70, R = 20, T = 20, B = 120;
    auto px = [&](double x) { return L + (std::log10(x) - lx0) / (lx1 - lx0) * (W - L - R); };
    auto py = [&](double y) { return T + (ly1 - std::log10(y)) / (ly1 - ly0) * (H - T - B); };
    std::fprintf(f, "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%.0f\" height=\"%.0f\" font-family=\"sans-serif\" font-size=\"12\">\n", W, H);
    std::fprintf(f, "<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n");
    for (double e = lx0; e <= lx1; ++e) {
      std::fprintf(f, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#ddd\"/>\n", px(std::pow(10, e)), T, px(std::pow(10, e)), H - B);
      std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%g</text>\n", px(std::pow(10, e)), H - B + 16, std::pow(10, e));
    }
    for (double e = ly0; e <= ly1; ++e) {
      std::fprintf(f, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#ddd\"/>\n", L, py(std::pow(10, e)), W - R, py(std::pow(10, e)));
      std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"end\">%g</text>\n", L - 6, py(std::pow(10, e)) + 4, std::pow(10, e));
    }
    std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%s</text>\n", (L + W - R) / 2, H - B + 34, xl_.c_str());
    std::fprintf(f, "<text transform=\"translate(16,%.1f) rotate(-90)\" text-anchor=\"middle\">%s</text>\n", (T + H - B) / 2, yl_.c_str());
    const char* colors[] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e"};
    for (std::size_t k = 0; k < series_.size(); ++k) {
      const char* c = colors[k % 5];
      std::fprintf(f, "<polyline fill=\"none\" stroke=\"%s\" stroke-width=\"2\" points=\"", c);
      for (const auto& p : series_[k].pts) std::fprintf(f, "%.1f,%.1f ", px(p.first), py(p.second));
      std::fprintf(f, "\"/>\n");
      for (const auto& p : series_[k].pts) std::fprintf(f, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"3\" fill=\"%s\"/>\n", px(p.first), py(p.second), c);
      const double ly = H - B + 52 + 16.0 * static_cast<double>(k);
      std::fprintf(f, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" stroke-width=\"2\"/>\n", L, ly - 4, L + 24, ly - 4, c);
      std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\">%s</text>\n", L + 30, ly, series_[k].name.c_str());
    }
    std::fprintf(f, "</svg>\n");
    std::fclose(f);
    return true;
  }

 private:
  struct Series { std::string name; std::vector<std::pair<double, double>> pts; };
  std::string xl_, yl_;
  std::vector<Series> series_;
};

}  // namespace swba::mg
