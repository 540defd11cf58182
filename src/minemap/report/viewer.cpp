#include "minemap/report/viewer.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <span>
#include <sstream>

#include "minemap/report/html.hpp"

namespace minemap::report::detail {

namespace {

static_assert(std::endian::native == std::endian::little,
              "viewer.js reads the blobs as little-endian typed arrays");

// Indices of at most cap of n elements, evenly spread and deterministic.
std::vector<std::size_t> evenly_kept(std::size_t n, std::size_t cap) {
  std::vector<std::size_t> kept;
  const std::size_t count = std::min(n, cap);
  kept.reserve(count);
  for (std::size_t i = 0; i < count; ++i) kept.push_back(i * n / count);
  return kept;
}

// Bounding-box centre of everything shown: the blobs hold float offsets from it, so map
// coordinates far from zero (a mine grid) keep their millimetres.
Eigen::Vector3d scene_origin(const RunReport& r) {
  Eigen::Vector3d low = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d high = -low;
  auto add = [&](const Eigen::Vector3d& p) {
    if (!p.allFinite()) return;
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  };
  for (const auto& p : r.dense_cloud.points) add(p.cast<double>());
  for (const auto& p : r.occupied_voxels) add(p.cast<double>());
  for (const auto& p : r.path) add(p);
  for (const auto& pose : r.estimate) add(pose.world_from_camera.translation());
  for (const auto& pose : r.groundtruth) add(pose.world_from_camera.translation());
  if (!std::isfinite(low.x())) return Eigen::Vector3d::Zero();
  return 0.5 * (low + high);
}

std::string float_blob(const std::vector<float>& values) {
  std::vector<unsigned char> bytes(values.size() * sizeof(float));
  if (!values.empty()) std::memcpy(bytes.data(), values.data(), bytes.size());
  return html::base64(bytes);
}

// Non-finite positions (a lost frame, a bad depth) are left out: WebGL cannot draw them.
void push(std::vector<float>& out, const Eigen::Vector3d& p, const Eigen::Vector3d& origin) {
  if (!p.allFinite()) return;
  for (int k = 0; k < 3; ++k) out.push_back(static_cast<float>(p[k] - origin[k]));
}

std::string trajectory_blob(const Trajectory& trajectory, const Eigen::Vector3d& origin) {
  std::vector<float> xyz;
  xyz.reserve(trajectory.size() * 3);
  for (const auto& pose : trajectory) push(xyz, pose.world_from_camera.translation(), origin);
  return float_blob(xyz);
}

// Positions as uint16 per axis, p = low + q * step (relative to the origin): 6 bytes a point
// instead of 12. Voxel centres on a grid of edge grid_m keep their exact grid index when the
// span fits in 16 bits; anything else is spread over the 65536 steps of its extent.
nlohmann::json quantized(const std::vector<Eigen::Vector3d>& positions, double grid_m) {
  Eigen::Vector3d low = Eigen::Vector3d::Zero(), high = Eigen::Vector3d::Zero();
  if (!positions.empty()) low = high = positions.front();
  for (const auto& p : positions) {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  constexpr double kSteps = 65535.0;
  bool on_grid = grid_m > 0.0 && ((high - low) / grid_m).maxCoeff() <= kSteps;
  for (std::size_t i = 0; on_grid && i < positions.size(); ++i) {
    const Eigen::Vector3d index = (positions[i] - low) / grid_m;
    on_grid = (index - index.array().round().matrix()).cwiseAbs().maxCoeff() < 0.01;
  }
  const Eigen::Vector3d step = on_grid ? Eigen::Vector3d(Eigen::Vector3d::Constant(grid_m))
                                       : Eigen::Vector3d(((high - low) / kSteps).cwiseMax(1e-9));
  std::vector<std::uint16_t> q;
  q.reserve(positions.size() * 3);
  for (const auto& p : positions) {
    for (int k = 0; k < 3; ++k) {
      q.push_back(static_cast<std::uint16_t>(
          std::clamp(std::lround((p[k] - low[k]) / step[k]), 0L, 65535L)));
    }
  }
  std::vector<unsigned char> bytes(q.size() * sizeof(std::uint16_t));
  if (!q.empty()) std::memcpy(bytes.data(), q.data(), bytes.size());
  return {{"low", {low.x(), low.y(), low.z()}},
          {"step", {step.x(), step.y(), step.z()}},
          {"data", html::base64(bytes)}};
}

struct Kept {
  std::size_t points = 0, voxels = 0;
};

nlohmann::json viewer_data(const RunReport& r, const ViewerLimits& limits, Kept& kept) {
  const Eigen::Vector3d origin = scene_origin(r);
  const PointCloud& cloud = r.dense_cloud;
  const bool colored = cloud.colors.size() == cloud.points.size();
  std::vector<Eigen::Vector3d> points, voxels;
  std::vector<float> path;
  std::vector<unsigned char> colors;
  for (const std::size_t i : evenly_kept(cloud.points.size(), limits.max_points)) {
    if (!cloud.points[i].allFinite()) continue;
    points.push_back(cloud.points[i].cast<double>() - origin);
    if (colored)
      colors.insert(colors.end(), {cloud.colors[i].r, cloud.colors[i].g, cloud.colors[i].b});
  }
  for (const std::size_t i : evenly_kept(r.occupied_voxels.size(), limits.max_voxels)) {
    if (r.occupied_voxels[i].allFinite())
      voxels.push_back(r.occupied_voxels[i].cast<double>() - origin);
  }
  for (const auto& p : r.path) push(path, p, origin);
  kept.points = points.size();
  kept.voxels = voxels.size();
  return {{"origin", {origin.x(), origin.y(), origin.z()}},
          {"voxel_size", r.voxel_size_m},
          {"points", quantized(points, 0.0)},
          {"colors", html::base64(colors)},
          {"voxels", quantized(voxels, r.voxel_size_m)},
          {"path", float_blob(path)},
          {"estimate", trajectory_blob(r.estimate, origin)},
          {"groundtruth", trajectory_blob(r.groundtruth, origin)}};
}

std::string shown(std::size_t kept, std::size_t total, std::size_t cap, const std::string& what) {
  if (kept == total) return "all " + std::to_string(total) + " " + what;
  std::string text = std::to_string(kept) + " of " + std::to_string(total) + " " + what;
  if (total > cap) {
    text += " (1 in " + html::fixed(static_cast<double>(total) / static_cast<double>(cap), 1) +
            ", evenly by index: the page caps them at " + std::to_string(cap) + ")";
  } else {
    text += " (the non-finite ones left out)";
  }
  return text;
}

std::string toggle(const std::string& id, const std::string& label, const std::string& color,
                   bool present) {
  return "<label><input type=\"checkbox\" id=\"show-" + id + "\"" +
         (present ? " checked" : " disabled") +
         "> <span class=\"swatch\" style=\"background:" + color + "\"></span>" + label +
         "</label>\n";
}

// JSON is safe inside <script> once "</" cannot close it; "<\/" is the same JSON string.
std::string script_safe(std::string json) {
  for (std::size_t at = json.find("</"); at != std::string::npos; at = json.find("</", at)) {
    json.replace(at, 2, "<\\/");
  }
  return json;
}

}  // namespace

std::string viewer_section(const RunReport& r, const ViewerLimits& limits) {
  Kept kept;
  const nlohmann::json data = viewer_data(r, limits, kept);
  const auto& origin = data["origin"];
  std::ostringstream out;
  out << "<section id=\"view3d\">\n<h2>3D view</h2>\n<div class=\"viewer-bar\">\n"
      << toggle("cloud", "dense cloud", r.dense_cloud.has_colors() ? "#c8a26b" : "#9aa0a6",
                !r.dense_cloud.empty())
      << toggle("voxels", "occupied voxels", "#2a6bd9", !r.occupied_voxels.empty())
      << toggle("path", "path", "#3ddc84", !r.path.empty())
      << toggle("estimate", "estimate", "#ff4d4d", !r.estimate.empty())
      << toggle("groundtruth", "ground truth", "#f5f5f5", !r.groundtruth.empty())
      << "<span class=\"hint\">drag: rotate &middot; wheel: zoom &middot; right-drag: pan "
         "&middot; double-click: reset</span>\n</div>\n<div id=\"viewer\"></div>\n"
      << "<p class=\"note\">Showing "
      << shown(kept.points, r.dense_cloud.size(), limits.max_points, "points") << " and "
      << shown(kept.voxels, r.occupied_voxels.size(), limits.max_voxels, "voxels") << " of "
      << html::fixed(r.voxel_size_m * 100.0, 1)
      << " cm, voxels coloured by height. Coordinates are relative to ("
      << html::fixed(origin[0].get<double>(), 3) << ", " << html::fixed(origin[1].get<double>(), 3)
      << ", " << html::fixed(origin[2].get<double>(), 3)
      << ") m in the world frame, z up; the axes are x red, y green, z blue. "
      << html::escape(r.view_note) << "</p>\n"
      << "<script id=\"viewer-data\" type=\"application/json\">" << script_safe(data.dump())
      << "</script>\n</section>\n";
  return out.str();
}

}  // namespace minemap::report::detail
