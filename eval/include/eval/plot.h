// A small line-chart rasterizer for the evaluation's figures (error against triangle count):
// panels of log-log polylines with markers, axes, ticks, a legend and titles, written as PNG
// (stb_image_write; text from stb_easy_font). No other dependency.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace pm::eval {

struct Series {
  std::string name;
  std::vector<double> x, y;  // points in order; non-positive or non-finite values are skipped
  uint32_t rgb = 0x000000;   // 0xRRGGBB
  bool dashed = false;
};

struct Panel {
  std::string title;
  std::string x_label, y_label;
  std::vector<Series> series;
};

// Panels laid out `columns` to a row, each panel_width x panel_height pixels, both axes
// logarithmic. Returns false (and says why in *error) if the file cannot be written.
bool write_chart_png(const std::string& path, const std::vector<Panel>& panels, int columns, int panel_width,
                     int panel_height, std::string* error = nullptr);

}  // namespace pm::eval
