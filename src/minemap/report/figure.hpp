#pragma once
// Line plots for reports and `--plot`: panels side by side, written as SVG or PNG.

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "minemap/geometry/point_cloud.hpp"

namespace minemap::report {

struct Series {
  std::string label;
  std::vector<Eigen::Vector2d> points;
  Rgb8 color{31, 119, 180};
  bool dashed = false;
};

struct Panel {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<Series> series;
  bool equal_aspect = false;  // same scale on both axes (top views)
};

// The panels as one SVG document, what write_figure writes for .svg; its viewBox lets a page
// scale it to the width at hand.
[[nodiscard]] std::string figure_svg(const std::vector<Panel>& panels);

// By extension: .svg or .png; written atomically. Throws InputError otherwise.
void write_figure(const std::filesystem::path& file, const std::vector<Panel>& panels);

}  // namespace minemap::report
