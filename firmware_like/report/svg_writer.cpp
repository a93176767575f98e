// SvgWriter: the drawing primitives of the report's plots, written straight to a FILE* in
// pixel coordinates (the header describes both levels; the axes and plots built on these
// are in svg_axes.cpp). Every number goes through Num (clamped to +-kMaxPixel, two
// decimals, no "-0.00"), every attribute string through Escaped; a non-finite position
// drops its element and counts it, a non-finite polyline point splits the polyline.
#include "firmware_like/report/svg_writer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace swba::report {

namespace {
// Pixel coordinates beyond this are clamped: data far outside a fixed range would
// otherwise print hundreds of digits (the clip region hides them anyway).
constexpr double kMaxPixel = 1e6;

bool Finite(double a) noexcept { return std::isfinite(a); }
bool Finite(double a, double b) noexcept { return std::isfinite(a) && std::isfinite(b); }
bool Visible(const char* paint) noexcept {
  return paint != nullptr && std::strcmp(paint, "none") != 0;
}
}  // namespace

const char* color::Palette(std::size_t i) noexcept {
  static constexpr const char* kColors[] = {kBlue,  kOrange, kGreen, kRed,   kPurple,
                                            kBrown, kPink,   kGrey,  kOlive, kCyan};
  return kColors[i % (sizeof(kColors) / sizeof(kColors[0]))];
}

// ---- SvgWriter ----

void SvgWriter::Check(int rc) noexcept {
  if (rc < 0) failed_ = true;
}

void SvgWriter::Raw(const char* s) noexcept {
  if (f_ == nullptr) return;
  Check(std::fputs(s, f_));
}

void SvgWriter::Num(double v) noexcept {
  if (f_ == nullptr) return;
  v = std::clamp(v, -kMaxPixel, kMaxPixel);
  if (std::fabs(v) < 0.005) v = 0.0;  // no "-0.00"
  Check(std::fprintf(f_, "%.2f", v));
}

void SvgWriter::Attr(const char* name, double v) noexcept {
  if (f_ == nullptr) return;
  Check(std::fprintf(f_, " %s=\"", name));
  Num(v);
  Raw("\"");
}

void SvgWriter::StyleAttrs(const Style& s) noexcept {
  if (f_ == nullptr) return;
  Raw(" stroke=\"");
  Escaped(Visible(s.stroke) ? s.stroke : "none");
  Raw("\" fill=\"");
  Escaped(Visible(s.fill) ? s.fill : "none");
  Raw("\"");
  if (Visible(s.stroke)) Attr("stroke-width", Finite(s.stroke_width) ? s.stroke_width : 1.0);
  if (Finite(s.opacity) && s.opacity < 1.0) {
    Check(std::fprintf(f_, " opacity=\"%.3f\"", std::max(0.0, s.opacity)));
  }
  if (s.dash != nullptr && Visible(s.stroke)) {
    Raw(" stroke-dasharray=\"");
    Escaped(s.dash);
    Raw("\"");
  }
}

void SvgWriter::Escaped(const char* s) noexcept {
  if (f_ == nullptr || s == nullptr) return;
  for (; *s != '\0'; ++s) {
    switch (*s) {
      case '&': Raw("&amp;"); break;
      case '<': Raw("&lt;"); break;
      case '>': Raw("&gt;"); break;
      case '"': Raw("&quot;"); break;
      case '\'': Raw("&apos;"); break;
      default:
        // Control characters are not allowed in XML 1.0 text: replace them.
        if (static_cast<unsigned char>(*s) < 0x20 && *s != '\t' && *s != '\n') {
          Check(std::fputc('?', f_));
        } else {
          Check(std::fputc(*s, f_));
        }
    }
  }
}

Status SvgWriter::Begin(std::FILE* f, double width_px, double height_px) noexcept {
  if (f == nullptr) return Status(StatusCode::kInvalidArgument, "no file to write the SVG to");
  if (!Finite(width_px, height_px) || width_px <= 0.0 || height_px <= 0.0) {
    return Status(StatusCode::kInvalidArgument, "SVG size must be positive and finite");
  }
  f_ = f;
  failed_ = false;
  depth_ = 0;
  next_clip_id_ = 0;
  dropped_ = 0;
  poly_active_ = poly_open_ = poly_have_first_ = false;
  Raw("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\"");
  Attr("width", width_px);
  Attr("height", height_px);
  Raw(" viewBox=\"0 0 ");
  Num(width_px);
  Raw(" ");
  Num(height_px);
  Raw("\" font-family=\"sans-serif\">\n");
  return ok() ? Status::Ok() : Status(StatusCode::kIoError, "writing the SVG header failed");
}

Status SvgWriter::End() noexcept {
  if (f_ == nullptr) return Status(StatusCode::kFailedPrecondition, "SVG End without Begin");
  if (poly_active_) PolylineEnd();
  while (depth_ > 0) EndGroup();
  Raw("</svg>\n");
  if (std::fflush(f_) != 0 || std::ferror(f_) != 0) failed_ = true;
  const bool good = !failed_;
  f_ = nullptr;
  return good ? Status::Ok() : Status(StatusCode::kIoError, "writing the SVG failed");
}

void SvgWriter::Rect(double x, double y, double w, double h, const Style& s) noexcept {
  if (f_ == nullptr) return;
  if (!Finite(x, y) || !Finite(w, h)) {
    ++dropped_;
    return;
  }
  if (w < 0.0) {
    x += w;
    w = -w;
  }
  if (h < 0.0) {
    y += h;
    h = -h;
  }
  Raw("<rect");
  Attr("x", x);
  Attr("y", y);
  Attr("width", w);
  Attr("height", h);
  StyleAttrs(s);
  Raw("/>\n");
}

void SvgWriter::Line(double x1, double y1, double x2, double y2, const Style& s) noexcept {
  if (f_ == nullptr) return;
  if (!Finite(x1, y1) || !Finite(x2, y2)) {
    ++dropped_;
    return;
  }
  Raw("<line");
  Attr("x1", x1);
  Attr("y1", y1);
  Attr("x2", x2);
  Attr("y2", y2);
  StyleAttrs(s);
  Raw("/>\n");
}

void SvgWriter::Circle(double cx, double cy, double r, const Style& s) noexcept {
  if (f_ == nullptr) return;
  if (!Finite(cx, cy) || !Finite(r) || r < 0.0) {
    ++dropped_;
    return;
  }
  Raw("<circle");
  Attr("cx", cx);
  Attr("cy", cy);
  Attr("r", r);
  StyleAttrs(s);
  Raw("/>\n");
}

void SvgWriter::Marker(MarkerShape shape, double x, double y, double size_px,
                       const Style& s) noexcept {
  if (f_ == nullptr) return;
  if (!Finite(x, y) || !Finite(size_px) || size_px < 0.0) {
    ++dropped_;
    return;
  }
  const double h = 0.5 * size_px;
  switch (shape) {
    case MarkerShape::kCircle: Circle(x, y, h, s); break;
    case MarkerShape::kSquare: Rect(x - h, y - h, size_px, size_px, s); break;
    case MarkerShape::kCross:
      Line(x - h, y - h, x + h, y + h, s);
      Line(x - h, y + h, x + h, y - h, s);
      break;
    case MarkerShape::kTriangle:
      // A <polygon> of its own: does not disturb a streamed polyline.
      Raw("<polygon points=\"");
      Num(x);
      Raw(",");
      Num(y - h);
      Raw(" ");
      Num(x + h);
      Raw(",");
      Num(y + h);
      Raw(" ");
      Num(x - h);
      Raw(",");
      Num(y + h);
      Raw("\"");
      StyleAttrs(s);
      Raw("/>\n");
      break;
  }
}

void SvgWriter::OpenPolylineElement() noexcept {
  Raw("<polyline");
  if (poly_class_ != nullptr) {
    Raw(" class=\"");
    Escaped(poly_class_);
    Raw("\"");
  }
  StyleAttrs(poly_style_);
  Raw(" stroke-linejoin=\"round\" points=\"");
  Num(poly_first_x_);
  Raw(",");
  Num(poly_first_y_);
  poly_open_ = true;
}

void SvgWriter::PolylineBegin(const Style& s, const char* css_class) noexcept {
  if (poly_active_) PolylineEnd();
  poly_style_ = s;
  poly_class_ = css_class;
  poly_active_ = true;
  poly_open_ = false;
  poly_have_first_ = false;
}

void SvgWriter::PolylinePoint(double x, double y) noexcept {
  if (f_ == nullptr || !poly_active_) return;
  if (!Finite(x, y)) {
    ++dropped_;
    if (poly_open_) {
      Raw("\"/>\n");
      poly_open_ = false;
    }
    poly_have_first_ = false;
    return;
  }
  if (!poly_have_first_) {
    poly_first_x_ = x;
    poly_first_y_ = y;
    poly_have_first_ = true;
    return;
  }
  if (!poly_open_) OpenPolylineElement();
  Raw(" ");
  Num(x);
  Raw(",");
  Num(y);
}

void SvgWriter::PolylineEnd() noexcept {
  if (!poly_active_) return;
  if (poly_open_) Raw("\"/>\n");
  poly_active_ = poly_open_ = poly_have_first_ = false;
}

void SvgWriter::Polyline(const double* x, const double* y, std::size_t n, const Style& s,
                         const char* css_class) noexcept {
  if (x == nullptr || y == nullptr) return;
  PolylineBegin(s, css_class);
  for (std::size_t i = 0; i < n; ++i) PolylinePoint(x[i], y[i]);
  PolylineEnd();
}

void SvgWriter::Text(double x, double y, const char* text, const TextStyle& s) noexcept {
  if (f_ == nullptr || text == nullptr) return;
  if (!Finite(x, y)) {
    ++dropped_;
    return;
  }
  Raw("<text");
  Attr("x", x);
  Attr("y", y);
  Attr("font-size", Finite(s.size_px) ? s.size_px : 12.0);
  switch (s.anchor) {
    case TextAnchor::kStart: break;
    case TextAnchor::kMiddle: Raw(" text-anchor=\"middle\""); break;
    case TextAnchor::kEnd: Raw(" text-anchor=\"end\""); break;
  }
  if (s.bold) Raw(" font-weight=\"bold\"");
  Raw(" fill=\"");
  Escaped(Visible(s.fill) ? s.fill : color::kBlack);
  Raw("\"");
  if (Finite(s.rotate_deg) && s.rotate_deg != 0.0) {
    Raw(" transform=\"rotate(");
    Num(s.rotate_deg);
    Raw(" ");
    Num(x);
    Raw(" ");
    Num(y);
    Raw(")\"");
  }
  Raw(">");
  Escaped(text);
  Raw("</text>\n");
}

void SvgWriter::Comment(const char* text) noexcept {
  if (f_ == nullptr || text == nullptr) return;
  Raw("<!-- ");
  // "--" is not allowed inside a comment.
  for (const char* p = text; *p != '\0'; ++p) {
    Check(std::fputc((*p == '-' && p[1] == '-') ? '=' : *p, f_));
  }
  Raw(" -->\n");
}

void SvgWriter::BeginGroup(double dx, double dy) noexcept {
  if (f_ == nullptr) return;
  if (depth_ >= kMaxDepth) {
    failed_ = true;  // a programming error in the plot code; End() reports it
    return;
  }
  if (!Finite(dx, dy)) {
    ++dropped_;
    dx = dy = 0.0;
  }
  Raw("<g transform=\"translate(");
  Num(dx);
  Raw(",");
  Num(dy);
  Raw(")\">\n");
  ++depth_;
}

void SvgWriter::BeginClippedGroup(const PixelRect& clip) noexcept {
  if (f_ == nullptr) return;
  if (depth_ >= kMaxDepth) {
    failed_ = true;
    return;
  }
  const int id = next_clip_id_++;
  Check(std::fprintf(f_, "<defs><clipPath id=\"swba_clip%d\"><rect", id));
  Attr("x", clip.x);
  Attr("y", clip.y);
  Attr("width", std::max(0.0, clip.width));
  Attr("height", std::max(0.0, clip.height));
  Check(std::fprintf(f_, "/></clipPath></defs>\n<g clip-path=\"url(#swba_clip%d)\">\n", id));
  ++depth_;
}

void SvgWriter::EndGroup() noexcept {
  if (f_ == nullptr || depth_ == 0) return;
  if (poly_active_) PolylineEnd();
  Raw("</g>\n");
  --depth_;
}

}  // namespace swba::report
