#include "eval/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

// Third-party single-header libraries (Debian libstb-dev), compiled here only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb_image_write.h>
#include <stb_easy_font.h>
#pragma GCC diagnostic pop

namespace pm::eval {
namespace {

struct Rgb {
  float r, g, b;
};
Rgb rgb_of(uint32_t c) { return {float((c >> 16) & 255), float((c >> 8) & 255), float(c & 255)}; }

class Canvas {
 public:
  Canvas(int w, int h) : w_(w), h_(h), px_(std::size_t(w) * std::size_t(h) * 3, 255) {}
  int width() const { return w_; }
  int height() const { return h_; }
  const unsigned char* data() const { return px_.data(); }

  void blend(int x, int y, Rgb c, float a) {
    if (x < clip_x0_ || y < clip_y0_ || x >= clip_x1_ || y >= clip_y1_ || a <= 0.0f) return;
    a = std::min(a, 1.0f);
    unsigned char* p = &px_[(std::size_t(y) * std::size_t(w_) + std::size_t(x)) * 3];
    p[0] = (unsigned char)std::lround(p[0] + (c.r - p[0]) * a);
    p[1] = (unsigned char)std::lround(p[1] + (c.g - p[1]) * a);
    p[2] = (unsigned char)std::lround(p[2] + (c.b - p[2]) * a);
  }
  void fill(float x0, float y0, float x1, float y1, Rgb c) {
    for (int y = int(std::floor(y0)); y < int(std::ceil(y1)); ++y)
      for (int x = int(std::floor(x0)); x < int(std::ceil(x1)); ++x) {
        // Coverage of the pixel square by the rectangle.
        const float cx = std::max(0.0f, std::min(x1, float(x + 1)) - std::max(x0, float(x)));
        const float cy = std::max(0.0f, std::min(y1, float(y + 1)) - std::max(y0, float(y)));
        blend(x, y, c, cx * cy);
      }
  }
  // Anti-aliased thick segment; dash = 0 for a solid one, else the dash period in pixels.
  void line(float x0, float y0, float x1, float y1, float width, Rgb c, float dash = 0.0f, float phase = 0.0f) {
    const float r = width * 0.5f;
    const float dx = x1 - x0, dy = y1 - y0, len2 = dx * dx + dy * dy, len = std::sqrt(len2);
    const int bx0 = int(std::floor(std::min(x0, x1) - r - 1)), bx1 = int(std::ceil(std::max(x0, x1) + r + 1));
    const int by0 = int(std::floor(std::min(y0, y1) - r - 1)), by1 = int(std::ceil(std::max(y0, y1) + r + 1));
    for (int y = by0; y <= by1; ++y)
      for (int x = bx0; x <= bx1; ++x) {
        const float px = float(x) + 0.5f - x0, py = float(y) + 0.5f - y0;
        float t = len2 > 0.0f ? (px * dx + py * dy) / len2 : 0.0f;
        t = std::clamp(t, 0.0f, 1.0f);
        if (dash > 0.0f && std::fmod(phase + t * len, dash) > 0.6f * dash) continue;
        const float ex = px - t * dx, ey = py - t * dy;
        blend(x, y, c, r + 0.5f - std::sqrt(ex * ex + ey * ey));
      }
  }
  void disc(float cx, float cy, float radius, Rgb c) {
    for (int y = int(cy - radius - 1); y <= int(cy + radius + 1); ++y)
      for (int x = int(cx - radius - 1); x <= int(cx + radius + 1); ++x) {
        const float ex = float(x) + 0.5f - cx, ey = float(y) + 0.5f - cy;
        blend(x, y, c, radius + 0.5f - std::sqrt(ex * ex + ey * ey));
      }
  }
  // Text with its top-left corner at (x, y), `scale` times stb_easy_font's size.
  void text(float x, float y, const std::string& s, float scale, Rgb c) {
    static char buffer[200000];
    std::vector<char> copy(s.begin(), s.end());
    copy.push_back('\0');
    const int quads = stb_easy_font_print(0, 0, copy.data(), nullptr, buffer, sizeof buffer);
    for (int q = 0; q < quads; ++q) {
      const float* v = reinterpret_cast<const float*>(buffer + q * 64);  // 4 vertices of 16 bytes
      const float qx0 = v[0], qy0 = v[1], qx1 = v[8], qy1 = v[9];  // corners 0 and 2
      fill(x + qx0 * scale, y + qy0 * scale, x + qx1 * scale, y + qy1 * scale, c);
    }
  }
  static float text_width(const std::string& s, float scale) {
    std::vector<char> copy(s.begin(), s.end());
    copy.push_back('\0');
    return float(stb_easy_font_width(copy.data())) * scale;
  }
  void set_clip(int x0, int y0, int x1, int y1) {
    clip_x0_ = std::max(0, x0), clip_y0_ = std::max(0, y0), clip_x1_ = std::min(w_, x1), clip_y1_ = std::min(h_, y1);
  }
  void reset_clip() { set_clip(0, 0, w_, h_); }

 private:
  int w_, h_;
  std::vector<unsigned char> px_;
  int clip_x0_ = 0, clip_y0_ = 0, clip_x1_ = std::numeric_limits<int>::max(),
      clip_y1_ = std::numeric_limits<int>::max();
};

bool usable(double v) { return std::isfinite(v) && v > 0.0; }

// A log axis over [lo, hi] (both > 0), padded, with tick values.
struct Axis {
  double lo = 1, hi = 10;  // log10 of the ends
  std::vector<double> ticks;
  double to_unit(double v) const { return (std::log10(v) - lo) / (hi - lo); }
};

Axis make_axis(double min, double max) {
  Axis a;
  if (!(min > 0.0)) min = 1.0;
  if (!(max > min)) max = min * 10.0;
  double l0 = std::log10(min), l1 = std::log10(max);
  const double pad = std::max(0.04 * (l1 - l0), 0.02);
  a.lo = l0 - pad;
  a.hi = l1 + pad;
  for (const std::vector<int>& mantissas : {std::vector<int>{1}, {1, 2, 5}, {1, 2, 3, 4, 5, 6, 7, 8, 9}}) {
    a.ticks.clear();
    for (int d = int(std::floor(a.lo)) - 1; d <= int(std::ceil(a.hi)); ++d)
      for (int m : mantissas) {
        const double v = m * std::pow(10.0, d);
        const double l = std::log10(v);
        if (l >= a.lo && l <= a.hi) a.ticks.push_back(v);
      }
    if (a.ticks.size() >= 4) break;
  }
  return a;
}

std::string tick_label(double v) {
  char s[32];
  if (v >= 1.0 && v < 1e6) {
    std::snprintf(s, sizeof s, "%g", v);
  } else {
    const int e = int(std::floor(std::log10(v) + 1e-9));
    const double m = v / std::pow(10.0, e);
    std::snprintf(s, sizeof s, "%ge%d", std::round(m * 10.0) / 10.0, e);
  }
  return s;
}

void draw_panel(Canvas& c, const Panel& panel, int ox, int oy, int w, int h) {
  const Rgb black{0, 0, 0}, grey{225, 225, 225}, dark{90, 90, 90};
  const float scale = 2.0f;
  const int left = 90, right = 16, top = 36, bottom = 56;
  const int x0 = ox + left, x1 = ox + w - right, y0 = oy + top, y1 = oy + h - bottom;
  double xmin = std::numeric_limits<double>::infinity(), xmax = 0, ymin = xmin, ymax = 0;
  for (const Series& s : panel.series)
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
      if (usable(s.x[i]) && usable(s.y[i])) {
        xmin = std::min(xmin, s.x[i]), xmax = std::max(xmax, s.x[i]);
        ymin = std::min(ymin, s.y[i]), ymax = std::max(ymax, s.y[i]);
      }
  const Axis ax = make_axis(xmin, xmax), ay = make_axis(ymin, ymax);
  auto X = [&](double v) { return float(x0 + ax.to_unit(v) * (x1 - x0)); };
  auto Y = [&](double v) { return float(y1 - ay.to_unit(v) * (y1 - y0)); };

  c.text(float(ox + left), float(oy + 10), panel.title, scale, black);
  // Grid lines at every tick; labels where they do not run into the previous one.
  float last_right = -1e9f;
  for (double t : ax.ticks) {
    c.line(X(t), float(y0), X(t), float(y1), 1.0f, grey);
    const std::string l = tick_label(t);
    const float lw = Canvas::text_width(l, scale), lx = X(t) - lw / 2;
    if (lx < last_right + 8) continue;
    c.text(lx, float(y1 + 8), l, scale, dark);
    last_right = lx + lw;
  }
  float last_top = 1e9f;
  for (double t : ay.ticks) {
    c.line(float(x0), Y(t), float(x1), Y(t), 1.0f, grey);
    if (Y(t) + 8 > last_top - 4) continue;
    const std::string l = tick_label(t);
    c.text(float(x0 - 8) - Canvas::text_width(l, scale), Y(t) - 6, l, scale, dark);
    last_top = Y(t) - 6;
  }
  c.line(float(x0), float(y0), float(x0), float(y1), 1.5f, black);
  c.line(float(x0), float(y1), float(x1), float(y1), 1.5f, black);
  c.line(float(x1), float(y0), float(x1), float(y1), 1.0f, dark);
  c.line(float(x0), float(y0), float(x1), float(y0), 1.0f, dark);
  c.text((x0 + x1) / 2.0f - Canvas::text_width(panel.x_label, scale) / 2, float(y1 + 32), panel.x_label, scale, black);
  c.text(float(ox + w) - right - Canvas::text_width(panel.y_label, scale), float(oy + 10), panel.y_label, scale, dark);

  c.set_clip(x0, y0, x1 + 1, y1 + 1);
  for (const Series& s : panel.series) {
    const Rgb col = rgb_of(s.rgb);
    float px = 0, py = 0, phase = 0;
    bool have = false;
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!usable(s.x[i]) || !usable(s.y[i])) continue;
      const float qx = X(s.x[i]), qy = Y(s.y[i]);
      if (have) {
        c.line(px, py, qx, qy, 2.2f, col, s.dashed ? 12.0f : 0.0f, phase);
        phase += std::hypot(qx - px, qy - py);
      }
      px = qx, py = qy, have = true;
    }
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
      if (usable(s.x[i]) && usable(s.y[i])) c.disc(X(s.x[i]), Y(s.y[i]), 3.6f, col);
  }
  c.reset_clip();

}

}  // namespace

bool write_chart_png(const std::string& path, const std::vector<Panel>& panels, int columns, int panel_width,
                     int panel_height, std::string* error) {
  columns = std::max(1, columns);
  const int rows = std::max(1, int((panels.size() + std::size_t(columns) - 1) / std::size_t(columns)));
  const int width = columns * panel_width;
  const float scale = 2.0f;
  // One legend for every panel, across the top: each series name once, in first-seen order.
  std::vector<const Series*> legend;
  for (const Panel& p : panels)
    for (const Series& s : p.series)
      if (std::none_of(legend.begin(), legend.end(), [&](const Series* l) { return l->name == s.name; }))
        legend.push_back(&s);
  struct Item {
    const Series* s;
    float x, y;
  };
  std::vector<Item> items;
  float x = 20, y = 14;
  for (const Series* s : legend) {
    const float w = 44 + Canvas::text_width(s->name, scale) + 24;
    if (x + w > float(width) - 10 && x > 20) x = 20, y += 24;
    items.push_back({s, x, y});
    x += w;
  }
  const int header = legend.empty() ? 0 : int(y) + 28;
  Canvas c(width, rows * panel_height + header);
  for (const Item& it : items) {
    const Rgb col = rgb_of(it.s->rgb);
    c.line(it.x, it.y + 7, it.x + 32, it.y + 7, 2.2f, col, it.s->dashed ? 12.0f : 0.0f);
    c.disc(it.x + 16, it.y + 7, 3.6f, col);
    c.text(it.x + 40, it.y, it.s->name, scale, Rgb{0, 0, 0});
  }
  for (std::size_t i = 0; i < panels.size(); ++i)
    draw_panel(c, panels[i], int(i % std::size_t(columns)) * panel_width,
               header + int(i / std::size_t(columns)) * panel_height, panel_width, panel_height);
  if (!stbi_write_png(path.c_str(), c.width(), c.height(), 3, c.data(), c.width() * 3)) {
    if (error) *error = "cannot write " + path;
    return false;
  }
  return true;
}

}  // namespace pm::eval
