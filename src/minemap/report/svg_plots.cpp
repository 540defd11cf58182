#include "minemap/report/svg_plots.hpp"

#include <algorithm>
#include <iterator>

#include "minemap/report/figure.hpp"

namespace minemap::report::detail {

namespace {

// A polyline of more vertices than this is thinned evenly (keeping the last), so a long run
// keeps the page small; at plot size the difference does not show.
constexpr std::size_t kMaxPlotVertices = 4000;

// Non-finite points are dropped: they would spoil the axes of the whole plot.
std::vector<Eigen::Vector2d> thinned(const std::vector<Eigen::Vector2d>& all) {
  std::vector<Eigen::Vector2d> points;
  points.reserve(all.size());
  std::copy_if(all.begin(), all.end(), std::back_inserter(points),
               [](const Eigen::Vector2d& p) { return p.allFinite(); });
  if (points.size() <= kMaxPlotVertices) return points;
  std::vector<Eigen::Vector2d> out;
  out.reserve(kMaxPlotVertices + 1);
  for (std::size_t i = 0; i < kMaxPlotVertices; ++i) {
    out.push_back(points[i * points.size() / kMaxPlotVertices]);
  }
  out.push_back(points.back());
  return out;
}

std::vector<Eigen::Vector2d> top_view(const Trajectory& trajectory) {
  std::vector<Eigen::Vector2d> xy;
  xy.reserve(trajectory.size());
  for (const auto& pose : trajectory) xy.push_back(pose.world_from_camera.translation().head<2>());
  return thinned(xy);
}

// (distance travelled so far, z) per pose.
std::vector<Eigen::Vector2d> side_view(const Trajectory& trajectory) {
  std::vector<Eigen::Vector2d> sz;
  sz.reserve(trajectory.size());
  double distance_m = 0.0;
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    const Eigen::Vector3d& p = trajectory[i].world_from_camera.translation();
    if (i > 0) distance_m += (p - trajectory[i - 1].world_from_camera.translation()).norm();
    sz.emplace_back(distance_m, p.z());
  }
  return thinned(sz);
}

std::string figure(const std::string& svg, const std::string& caption) {
  return "<figure>\n" + svg + "<figcaption>" + caption + "</figcaption>\n</figure>\n";
}

}  // namespace

std::string trajectory_svg(const RunReport& r) {
  if (r.estimate.empty()) return {};
  const Rgb8 estimate_color{214, 39, 40}, groundtruth_color{90, 90, 90};
  const bool has_gt = !r.groundtruth.empty();
  Panel top{"Top view", "x (m)", "y (m)", {}, true};
  Panel side{"Side view", "distance along the trajectory (m)", "z (m)", {}, false};
  if (has_gt) {
    top.series.push_back({"ground truth", top_view(r.groundtruth), groundtruth_color, true});
    side.series.push_back({"ground truth", side_view(r.groundtruth), groundtruth_color, true});
  }
  top.series.push_back({"estimate", top_view(r.estimate), estimate_color, false});
  side.series.push_back({"estimate", side_view(r.estimate), estimate_color, false});
  return figure(figure_svg({top, side}),
                has_gt ? "Estimated trajectory (solid) against the ground truth (dashed), world "
                         "frame, z up."
                       : "Estimated trajectory, world frame, z up (no ground truth).");
}

std::string ape_svg(const RunReport& r) {
  if (r.ape_over_time.empty()) return {};
  Panel ape{"Absolute position error", "time (s)", "error (m)", {}, false};
  ape.series.push_back({"APE", thinned(r.ape_over_time), Rgb8{31, 119, 180}, false});
  return figure(figure_svg({ape}), "Absolute position error of the estimate over time.");
}

}  // namespace minemap::report::detail
