#include "minemap/slam/matcher.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace minemap::slam {

WindowMatch best_in_window(const Frame& frame, const Eigen::Vector2d& pixel,
                           std::optional<double> u_right, double radius, int min_octave,
                           int max_octave, const Descriptor& descriptor,
                           const std::vector<MapPointId>& taken) {
  WindowMatch best;
  for (int i : frame.grid.features_in_area(frame.features, pixel, radius, min_octave, max_octave)) {
    const auto index = static_cast<std::size_t>(i);
    if (!taken.empty() && taken[index] != kNoId) continue;
    const Feature& f = frame.features[index];
    if (u_right && f.has_depth() && std::abs(*u_right - f.u_right) > radius) continue;
    const int d = hamming_distance(descriptor, frame.descriptors[index]);
    if (d < best.distance) {
      best.second_distance = best.distance;
      best.second_octave =
          best.feature >= 0 ? frame.features[static_cast<std::size_t>(best.feature)].octave : -1;
      best.distance = d;
      best.feature = i;
    } else if (d < best.second_distance) {
      best.second_distance = d;
      best.second_octave = f.octave;
    }
  }
  return best;
}

std::optional<PointPrediction> predict_in_view(const MapPoint& point,
                                               const Rigid3d& camera_from_world,
                                               const RgbdCamera& camera, double min_view_cosine) {
  const Eigen::Vector3d p = camera_from_world * point.position_world;
  if (p.z() <= 0.0) return std::nullopt;
  PointPrediction prediction;
  prediction.pixel = camera.project(p);
  if (!camera.in_image(prediction.pixel)) return std::nullopt;
  const Eigen::Vector3d center = camera_from_world.inverse().translation();
  const Eigen::Vector3d ray = point.position_world - center;
  const double distance = ray.norm();
  if (distance < 0.8 * point.min_distance_m || distance > 1.2 * point.max_distance_m) {
    return std::nullopt;
  }
  prediction.view_cosine = ray.dot(point.viewing_direction) / distance;
  if (prediction.view_cosine < min_view_cosine) return std::nullopt;
  prediction.u_right = prediction.pixel.x() - camera.bf / p.z();
  const int levels = static_cast<int>(camera.level_scales.size());
  const double log_scale = std::log(levels > 1 ? camera.level_scales[1] : 1.2);
  const int octave =
      static_cast<int>(std::ceil(std::log(point.max_distance_m / distance) / log_scale));
  prediction.octave = std::clamp(octave, 0, levels - 1);
  return prediction;
}

std::vector<std::size_t> inconsistent_rotations(const std::vector<float>& angle_differences_rad) {
  constexpr int kBins = 30;
  std::array<std::vector<std::size_t>, kBins> histogram;
  for (std::size_t i = 0; i < angle_differences_rad.size(); ++i) {
    double turns = angle_differences_rad[i] / (2.0 * std::numbers::pi);
    turns -= std::floor(turns);
    const int bin = std::min(kBins - 1, static_cast<int>(turns * kBins));
    histogram[static_cast<std::size_t>(bin)].push_back(i);
  }
  std::array<std::size_t, kBins> order{};
  for (std::size_t b = 0; b < order.size(); ++b) order[b] = b;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return histogram[a].size() > histogram[b].size();
  });
  // As ORB-SLAM: the second and third bins count only when at least a tenth of the first.
  const std::size_t first = histogram[order[0]].size();
  std::vector<bool> keep(kBins, false);
  keep[order[0]] = true;
  for (std::size_t k = 1; k < 3; ++k) {
    if (static_cast<double>(histogram[order[k]].size()) >= 0.1 * static_cast<double>(first)) {
      keep[order[k]] = true;
    }
  }
  std::vector<std::size_t> drop;
  for (std::size_t b = 0; b < histogram.size(); ++b) {
    if (!keep[b]) drop.insert(drop.end(), histogram[b].begin(), histogram[b].end());
  }
  std::sort(drop.begin(), drop.end());
  return drop;
}

int search_by_projection(const Frame& frame, const Rigid3d& camera_from_world,
                         const RgbdCamera& camera, const std::vector<ProjectionQuery>& queries,
                         const ProjectionSearchConfig& config, std::vector<MapPointId>& matches) {
  std::vector<int> matched_features;
  std::vector<float> angle_differences;
  bool check_rotation = false;
  for (const ProjectionQuery& q : queries) {
    const Eigen::Vector3d p = camera_from_world * q.position_world;
    if (p.z() <= 0.0) continue;
    const Eigen::Vector2d pixel = camera.project(p);
    if (!camera.in_image(pixel)) continue;
    const double u_right = pixel.x() - camera.bf / p.z();
    const WindowMatch m =
        best_in_window(frame, pixel, u_right, q.radius_px, q.octave - q.octave_window,
                       q.octave + q.octave_window, q.descriptor, matches);
    if (m.feature < 0 || m.distance > config.max_distance) continue;
    const int octave = frame.features[static_cast<std::size_t>(m.feature)].octave;
    if (m.second_octave == octave && m.distance > config.ratio * m.second_distance) continue;
    matches[static_cast<std::size_t>(m.feature)] = q.point;
    matched_features.push_back(m.feature);
    if (q.reference_angle_rad) {
      check_rotation = true;
      angle_differences.push_back(frame.features[static_cast<std::size_t>(m.feature)].angle_rad -
                                  *q.reference_angle_rad);
    } else {
      angle_differences.push_back(0.0f);
    }
  }
  int removed = 0;
  if (check_rotation) {
    for (std::size_t i : inconsistent_rotations(angle_differences)) {
      matches[static_cast<std::size_t>(matched_features[i])] = kNoId;
      ++removed;
    }
  }
  return static_cast<int>(matched_features.size()) - removed;
}

std::vector<MapPointId> match_by_descriptor(const KeyFrame& keyframe, const Frame& frame,
                                            const DescriptorMatchConfig& config) {
  // For every frame feature, the best keyframe feature that chose it.
  std::vector<int> best_source(frame.size(), -1), best_distance(frame.size(), 256);
  for (std::size_t k = 0; k < keyframe.points.size(); ++k) {
    if (keyframe.points[k] == kNoId) continue;
    int best = 256, second = 256, best_index = -1;
    for (std::size_t i = 0; i < frame.size(); ++i) {
      const int d = hamming_distance(keyframe.frame.descriptors[k], frame.descriptors[i]);
      if (d < best) {
        second = best;
        best = d;
        best_index = static_cast<int>(i);
      } else if (d < second) {
        second = d;
      }
    }
    if (best_index < 0 || best > config.max_distance || best > config.ratio * second) continue;
    const auto target = static_cast<std::size_t>(best_index);
    if (best < best_distance[target]) {
      best_distance[target] = best;
      best_source[target] = static_cast<int>(k);
    }
  }
  std::vector<MapPointId> matches(frame.size(), kNoId);
  std::vector<std::size_t> matched;
  std::vector<float> angle_differences;
  for (std::size_t i = 0; i < frame.size(); ++i) {
    if (best_source[i] < 0) continue;
    const auto k = static_cast<std::size_t>(best_source[i]);
    matches[i] = keyframe.points[k];
    matched.push_back(i);
    angle_differences.push_back(frame.features[i].angle_rad - keyframe.frame.features[k].angle_rad);
  }
  if (config.check_orientation) {
    for (std::size_t drop : inconsistent_rotations(angle_differences))
      matches[matched[drop]] = kNoId;
  }
  return matches;
}

}  // namespace minemap::slam
