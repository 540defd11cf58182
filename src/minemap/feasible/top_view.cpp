#include "minemap/feasible/top_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "minemap/io/atomic_file.hpp"

namespace minemap::feasible {

namespace {

const cv::Vec3b kRock(60, 60, 60), kUnknown(150, 150, 150), kFeasibleFloor(225, 225, 225),
    kVehicle(120, 200, 120), kReachable(60, 170, 40), kPath(40, 40, 220);

cv::Vec3b status_color(CellStatus s) {
  switch (s) {
    case CellStatus::kFeasible:
      return kFeasibleFloor;
    case CellStatus::kRock:
      return kRock;
    case CellStatus::kUnknown:
      return kUnknown;
    case CellStatus::kObstacle:
      return {30, 90, 200};  // orange-brown
    case CellStatus::kStep:
      return {40, 160, 230};
    case CellStatus::kSlope:
      return {180, 120, 200};
    case CellStatus::kHeadroom:
      return {200, 160, 60};
  }
  return kUnknown;
}

// Longest round length (1, 2, 5 x 10^k) not wider than a fifth of the picture.
double scale_bar_m(double width_m) {
  double bar = 1.0;
  for (double m : {0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0}) {
    if (m <= width_m / 5.0) bar = m;
  }
  return bar;
}

void draw_scale_bar(cv::Mat& image, int pixels_per_m_x, double metres_per_pixel) {
  (void)pixels_per_m_x;
  const double bar = scale_bar_m(image.cols * metres_per_pixel);
  const int length = static_cast<int>(bar / metres_per_pixel);
  const cv::Point a(10, image.rows - 12), b(10 + length, image.rows - 12);
  cv::line(image, a, b, cv::Scalar(0, 0, 0), 3);
  char text[32];
  std::snprintf(text, sizeof text, "%g m", bar);
  cv::putText(image, text, {a.x, a.y - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
}

void draw_legend(cv::Mat& image, const std::vector<std::pair<std::string, cv::Vec3b>>& items) {
  int y = 34;
  for (const auto& [label, color] : items) {
    cv::rectangle(image, {8, y - 10}, {20, y}, cv::Scalar(color[0], color[1], color[2]), cv::FILLED);
    cv::rectangle(image, {8, y - 10}, {20, y}, cv::Scalar(0, 0, 0), 1);
    cv::putText(image, label, {26, y}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    y += 15;
  }
}

}  // namespace

cv::Mat render_top_view(const FloorGrid& grid, const TopViewLayers& layers, const std::string& title) {
  const int scale = std::max(1, std::min(4, 1200 / std::max(1, std::max(grid.nx, grid.ny))));
  const int legend = 130;
  cv::Mat cells(grid.ny, grid.nx, CV_8UC3);
  for (int iy = 0; iy < grid.ny; ++iy) {
    for (int ix = 0; ix < grid.nx; ++ix) {
      const std::size_t i = static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid.nx) + static_cast<std::size_t>(ix);
      cv::Vec3b c = status_color(grid.at(ix, iy).status);
      if (layers.headings && layers.headings->masks[i] != 0) c = kVehicle;
      if (layers.reachable && (*layers.reachable)[i]) c = kReachable;
      cells.at<cv::Vec3b>(grid.ny - 1 - iy, ix) = c;  // +y up
    }
  }
  cv::Mat scaled;
  cv::resize(cells, scaled, {}, scale, scale, cv::INTER_NEAREST);
  cv::Mat image(scaled.rows + 40, scaled.cols + legend, CV_8UC3, cv::Scalar(255, 255, 255));
  scaled.copyTo(image(cv::Rect(legend, 20, scaled.cols, scaled.rows)));
  const auto to_pixel = [&](double x, double y) {
    const double u = (x / grid.resolution_m - grid.x0) * scale + legend;
    const double v = (grid.ny - (y / grid.resolution_m - grid.y0)) * scale + 20;
    return cv::Point(static_cast<int>(u), static_cast<int>(v));
  };
  if (layers.path && layers.path->size() > 1) {
    std::vector<cv::Point> points;
    for (const PathPose& p : *layers.path) points.push_back(to_pixel(p.x, p.y));
    cv::polylines(image, points, false, cv::Scalar(kPath[0], kPath[1], kPath[2]), 2, cv::LINE_AA);
  }
  for (const auto& [pose, label] : {std::pair{layers.start, "A"}, std::pair{layers.goal, "B"}}) {
    if (!pose) continue;
    const cv::Point p = to_pixel(pose->x, pose->y);
    const cv::Point tip = p + cv::Point(static_cast<int>(12 * std::cos(pose->heading_rad)),
                                        static_cast<int>(-12 * std::sin(pose->heading_rad)));
    cv::arrowedLine(image, p, tip, cv::Scalar(0, 0, 0), 2, cv::LINE_AA, 0, 0.4);
    cv::putText(image, label, p + cv::Point(4, -6), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(image, title, {8, 14}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  std::vector<std::pair<std::string, cv::Vec3b>> items{
      {"rock", kRock}, {"unknown", kUnknown}, {"floor", kFeasibleFloor},
      {"obstacle", status_color(CellStatus::kObstacle)}, {"step", status_color(CellStatus::kStep)},
      {"slope", status_color(CellStatus::kSlope)}, {"headroom", status_color(CellStatus::kHeadroom)}};
  if (layers.headings) items.push_back({"vehicle fits", kVehicle});
  if (layers.reachable) items.push_back({"reachable", kReachable});
  if (layers.path) items.push_back({"path", kPath});
  draw_legend(image, items);
  draw_scale_bar(image, scale, grid.resolution_m / scale);
  return image;
}

void write_map_server(const std::filesystem::path& pgm, const std::filesystem::path& yaml,
                      const FloorGrid& grid) {
  cv::Mat image(grid.ny, grid.nx, CV_8UC1);
  for (int iy = 0; iy < grid.ny; ++iy) {
    for (int ix = 0; ix < grid.nx; ++ix) {
      const CellStatus s = grid.at(ix, iy).status;
      image.at<std::uint8_t>(grid.ny - 1 - iy, ix) =
          s == CellStatus::kFeasible ? 254 : s == CellStatus::kUnknown ? 205 : 0;
    }
  }
  std::vector<unsigned char> bytes;
  cv::imencode(".pgm", image, bytes);
  io::write_atomically(pgm, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  });
  std::ostringstream text;
  text << "image: " << pgm.filename().string() << "\nresolution: " << grid.resolution_m
       << "\norigin: [" << grid.x0 * grid.resolution_m << ", " << grid.y0 * grid.resolution_m
       << ", 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  io::write_text_atomically(yaml, text.str());
}

cv::Mat render_distance_slice(const DistanceField& field, double z_m) {
  const int z = occupancy::floor_to_int(z_m / field.resolution());
  int x0 = 0, x1 = -1, y0 = 0, y1 = -1;
  bool any = false;
  for (std::size_t b = 0; b < field.block_count(); ++b) {
    const VoxelKey& k = field.block_coords(b);
    if (z < k.z * 8 || z > k.z * 8 + 7) continue;
    x0 = any ? std::min(x0, k.x * 8) : k.x * 8;
    y0 = any ? std::min(y0, k.y * 8) : k.y * 8;
    x1 = any ? std::max(x1, k.x * 8 + 7) : k.x * 8 + 7;
    y1 = any ? std::max(y1, k.y * 8 + 7) : k.y * 8 + 7;
    any = true;
  }
  if (!any) return cv::Mat(64, 256, CV_8UC3, cv::Scalar(150, 150, 150));
  cv::Mat values(y1 - y0 + 1, x1 - x0 + 1, CV_8UC1, cv::Scalar(0));
  cv::Mat held(values.size(), CV_8UC1, cv::Scalar(0));
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const std::optional<double> d = field.voxel_distance({x, y, z});
      if (!d) continue;
      held.at<std::uint8_t>(y1 - y, x - x0) = 255;
      values.at<std::uint8_t>(y1 - y, x - x0) =
          static_cast<std::uint8_t>(std::lround(255.0 * *d / field.config().max_distance_m));
    }
  }
  cv::Mat colored;
  cv::applyColorMap(values, colored, cv::COLORMAP_VIRIDIS);
  colored.setTo(cv::Scalar(0, 0, 0), values == 0);
  colored.setTo(cv::Scalar(150, 150, 150), held == 0);
  const int scale = std::max(1, std::min(4, 1200 / std::max(colored.cols, colored.rows)));
  cv::Mat image;
  cv::resize(colored, image, {}, scale, scale, cv::INTER_NEAREST);
  cv::copyMakeBorder(image, image, 0, 30, 0, 0, cv::BORDER_CONSTANT, cv::Scalar(255, 255, 255));
  draw_scale_bar(image, scale, field.resolution() / scale);
  return image;
}

}  // namespace minemap::feasible
