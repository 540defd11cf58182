#include "minemap/slam/frame.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace minemap::slam {

RgbdCamera RgbdCamera::create(const PinholeCamera& camera, const RgbdCameraConfig& config,
                              const std::vector<double>& level_scales) {
  RgbdCamera c;
  c.fx = camera.fx;
  c.fy = camera.fy;
  c.cx = camera.cx;
  c.cy = camera.cy;
  c.bf = camera.fx * config.virtual_baseline_m;
  c.close_depth_m = config.close_depth_factor * config.virtual_baseline_m;
  c.min_depth_m = config.min_depth_m;
  c.max_depth_m = config.max_depth_m;
  c.edge_depth_jump = config.edge_depth_jump;
  c.edge_window_radius_px = config.edge_window_radius_px;
  c.level_scales = level_scales;
  c.dust_filter = config.dust_filter;
  for (double s : level_scales) c.level_information.push_back(1.0 / (s * s));
  // Undistorted bounds: the extreme undistorted positions of the border pixels.
  c.min_pixel = Eigen::Vector2d::Constant(1e9);
  c.max_pixel = Eigen::Vector2d::Constant(-1e9);
  auto extend = [&](double u, double v) {
    const Eigen::Vector3d ray = camera.ray({u, v});
    const Eigen::Vector2d p(c.fx * ray.x() + c.cx, c.fy * ray.y() + c.cy);
    c.min_pixel = c.min_pixel.cwiseMin(p);
    c.max_pixel = c.max_pixel.cwiseMax(p);
  };
  for (int u = 0; u < camera.width; u += 8) {
    extend(u, 0.0);
    extend(u, camera.height - 1.0);
  }
  for (int v = 0; v < camera.height; v += 8) {
    extend(0.0, v);
    extend(camera.width - 1.0, v);
  }
  return c;
}

FeatureGrid::FeatureGrid(const RgbdCamera& camera, const std::vector<Feature>& features)
    : origin_(camera.min_pixel),
      cell_width_((camera.max_pixel.x() - camera.min_pixel.x()) / kColumns),
      cell_height_((camera.max_pixel.y() - camera.min_pixel.y()) / kRows),
      cells_(static_cast<std::size_t>(kColumns * kRows)) {
  for (std::size_t i = 0; i < features.size(); ++i) {
    const int c = static_cast<int>(std::floor((features[i].pixel.x() - origin_.x()) / cell_width_));
    const int r =
        static_cast<int>(std::floor((features[i].pixel.y() - origin_.y()) / cell_height_));
    if (c < 0 || r < 0 || c >= kColumns || r >= kRows) continue;
    cells_[static_cast<std::size_t>(r * kColumns + c)].push_back(static_cast<int>(i));
  }
}

std::vector<int> FeatureGrid::features_in_area(const std::vector<Feature>& features,
                                               const Eigen::Vector2d& pixel, double radius,
                                               int min_level, int max_level) const {
  std::vector<int> found;
  if (cells_.empty()) return found;
  const int c0 =
      std::max(0, static_cast<int>(std::floor((pixel.x() - radius - origin_.x()) / cell_width_)));
  const int c1 = std::min(
      kColumns - 1, static_cast<int>(std::floor((pixel.x() + radius - origin_.x()) / cell_width_)));
  const int r0 =
      std::max(0, static_cast<int>(std::floor((pixel.y() - radius - origin_.y()) / cell_height_)));
  const int r1 = std::min(
      kRows - 1, static_cast<int>(std::floor((pixel.y() + radius - origin_.y()) / cell_height_)));
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      for (int i : cells_[static_cast<std::size_t>(r * kColumns + c)]) {
        const Feature& f = features[static_cast<std::size_t>(i)];
        if (f.octave < min_level || (max_level >= 0 && f.octave > max_level)) continue;
        if (std::abs(f.pixel.x() - pixel.x()) < radius &&
            std::abs(f.pixel.y() - pixel.y()) < radius) {
          found.push_back(i);
        }
      }
    }
  }
  return found;
}

bool on_dust_speck(const cv::Mat& depth_m, int u, int v, const DustFilterConfig& config) {
  if (!config.enabled || depth_m.empty()) return false;
  const int r = config.window_radius_px;
  if (u - r < 0 || v - r < 0 || u + r >= depth_m.cols || v + r >= depth_m.rows) return false;
  std::vector<float> valid;
  valid.reserve(static_cast<std::size_t>((2 * r + 1) * (2 * r + 1)));
  for (int y = v - r; y <= v + r; ++y) {
    const float* row = depth_m.ptr<float>(y);
    for (int x = u - r; x <= u + r; ++x) {
      if (std::isfinite(row[x]) && row[x] > 0.0f) valid.push_back(row[x]);
    }
  }
  if (static_cast<int>(valid.size()) < config.min_valid_pixels) return false;
  const auto middle = valid.begin() + static_cast<std::ptrdiff_t>(valid.size() / 2);
  std::nth_element(valid.begin(), middle, valid.end());
  const double near = config.near_ratio * *middle;
  int near_pixels = 0;
  bool near_core = false;
  for (int y = v - r; y <= v + r; ++y) {
    const float* row = depth_m.ptr<float>(y);
    for (int x = u - r; x <= u + r; ++x) {
      if (!(std::isfinite(row[x]) && row[x] > 0.0f && row[x] < near)) continue;
      ++near_pixels;
      if (std::abs(x - u) <= config.core_radius_px && std::abs(y - v) <= config.core_radius_px) {
        near_core = true;
      }
    }
  }
  return near_core && near_pixels <= config.max_near_pixels;
}

bool on_depth_edge(const cv::Mat& depth_m, int u, int v, int radius_px, double jump) {
  if (!(jump > 0.0)) return false;
  float nearest = std::numeric_limits<float>::infinity(), farthest = 0.0f;
  for (int y = std::max(0, v - radius_px); y <= std::min(depth_m.rows - 1, v + radius_px); ++y) {
    const float* row = depth_m.ptr<float>(y);
    for (int x = std::max(0, u - radius_px); x <= std::min(depth_m.cols - 1, u + radius_px); ++x) {
      if (!(std::isfinite(row[x]) && row[x] > 0.0f)) continue;
      nearest = std::min(nearest, row[x]);
      farthest = std::max(farthest, row[x]);
    }
  }
  return farthest > nearest * (1.0 + jump);
}

Frame make_frame(std::size_t index, double timestamp_s, const OrbFeatures& orb,
                 const cv::Mat& depth_m, const PinholeCamera& camera, const RgbdCamera& rgbd,
                 const ExposureTiming& timing, double stereo_weight) {
  const Eigen::Quaterniond identity = Eigen::Quaterniond::Identity();
  const Eigen::Quaterniond& depth_from_color = timing.depth_from_color;
  const bool rotate = !depth_from_color.coeffs().isApprox(identity.coeffs());
  const bool rolling = timing.readout_fraction > 0.0 &&
                       !timing.turn_per_interval.coeffs().isApprox(identity.coeffs());
  const double rows = camera.height;
  Frame frame;
  frame.index = index;
  frame.timestamp_s = timestamp_s;
  frame.features.reserve(orb.keypoints.size());
  frame.descriptors.reserve(orb.keypoints.size());
  for (std::size_t k = 0; k < orb.keypoints.size(); ++k) {
    const OrbKeypoint& key = orb.keypoints[k];
    Feature f;
    const Eigen::Vector3d ray = camera.ray(key.pixel.cast<double>());
    // middle_from_row: the camera at the middle row's exposure from the camera at this row's.
    Eigen::Quaterniond middle_from_row = identity;
    if (rolling) {
      const double fraction = (key.pixel.y() - rows / 2.0) / rows * timing.readout_fraction;
      middle_from_row = identity.slerp(fraction, timing.turn_per_interval).inverse();
    }
    const Eigen::Vector3d ray_middle = rolling ? Eigen::Vector3d(middle_from_row * ray) : ray;
    f.pixel = {rgbd.fx * ray_middle.x() / ray_middle.z() + rgbd.cx,
               rgbd.fy * ray_middle.y() / ray_middle.z() + rgbd.cy};
    f.octave = key.octave;
    f.angle_rad = key.angle_rad;
    Eigen::Vector2d depth_pixel = key.pixel.cast<double>();
    if (rotate) {
      const std::optional<Eigen::Vector2d> p = camera.project(depth_from_color * ray);
      if (p) depth_pixel = *p;
    }
    const int u = static_cast<int>(std::lround(depth_pixel.x()));
    const int v = static_cast<int>(std::lround(depth_pixel.y()));
    if (on_dust_speck(depth_m, u, v, rgbd.dust_filter)) {
      ++frame.rejected_on_dust;
      continue;
    }
    if (!depth_m.empty() && u >= 0 && v >= 0 && u < depth_m.cols && v < depth_m.rows) {
      const double raw = depth_m.at<float>(v, u);
      // The depth along the ray (z = raw in the row's camera), seen from the middle row's.
      const double d = rolling ? raw * ray_middle.z() : raw;
      if (std::isfinite(d) && d >= rgbd.min_depth_m && d <= rgbd.max_depth_m &&
          !on_depth_edge(depth_m, u, v, rgbd.edge_window_radius_px, rgbd.edge_depth_jump)) {
        f.depth_m = d;
        f.u_right = f.pixel.x() - rgbd.bf / d;
        f.stereo_weight = stereo_weight;
      }
    }
    frame.features.push_back(f);
    frame.descriptors.push_back(orb.descriptors[k]);
  }
  frame.grid = FeatureGrid(rgbd, frame.features);
  return frame;
}

}  // namespace minemap::slam
