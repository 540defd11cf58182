#pragma once
// Feature matching: guided search around projected map points, and descriptor matching
// between a keyframe and a frame (our stand-in for bag-of-words matching).

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "minemap/geometry/rigid3.hpp"
#include "minemap/slam/frame.hpp"
#include "minemap/slam/map_store.hpp"

namespace minemap::slam {

struct WindowMatch {
  int feature = -1;  // -1: nothing below the distance threshold
  int distance = 256;
  int second_distance = 256;
  int second_octave = -1;
};

// The feature in the square window whose descriptor is nearest, skipping features for
// which `taken[i]` is true (empty: none taken). With an expected u_right (>= -1e9) features
// with depth must agree within the radius too.
[[nodiscard]] WindowMatch best_in_window(const Frame& frame, const Eigen::Vector2d& pixel,
                                         std::optional<double> u_right, double radius,
                                         int min_octave, int max_octave,
                                         const Descriptor& descriptor,
                                         const std::vector<MapPointId>& taken);

// Where a map point would appear in a camera, if it would: pixel, u_right, predicted
// octave, cosine between the viewing ray and the point's mean viewing direction.
struct PointPrediction {
  Eigen::Vector2d pixel;
  double u_right = 0.0;
  int octave = 0;
  double view_cosine = 1.0;
};
[[nodiscard]] std::optional<PointPrediction> predict_in_view(const MapPoint& point,
                                                             const Rigid3d& camera_from_world,
                                                             const RgbdCamera& camera,
                                                             double min_view_cosine);

struct ProjectionQuery {
  MapPointId point = kNoId;
  Eigen::Vector3d position_world;
  Descriptor descriptor{};
  int octave = 0;  // expected octave; searched within +- octave_window
  int octave_window = 1;
  double radius_px = 10.0;
  std::optional<float> reference_angle_rad;  // enables the rotation-consistency check
};

struct ProjectionSearchConfig {
  int max_distance = 100;  // ORB-SLAM's TH_HIGH
  double ratio = 0.8;      // best / second best when both lie on the same octave
};

// Fills matches[feature] (size frame.size(), kNoId = free) for queries that find a free
// feature; returns how many were added.
int search_by_projection(const Frame& frame, const Rigid3d& camera_from_world,
                         const RgbdCamera& camera, const std::vector<ProjectionQuery>& queries,
                         const ProjectionSearchConfig& config, std::vector<MapPointId>& matches);

struct DescriptorMatchConfig {
  int max_distance = 50;  // ORB-SLAM's TH_LOW
  double ratio = 0.7;
  bool check_orientation = true;
};

// Matches the keyframe's map points to the frame's features by descriptor alone:
// mutual nearest neighbours passing the ratio test and the rotation-consistency check.
// Returns per frame feature the matched map point (kNoId if none).
[[nodiscard]] std::vector<MapPointId> match_by_descriptor(const KeyFrame& keyframe,
                                                          const Frame& frame,
                                                          const DescriptorMatchConfig& config);

// ORB-SLAM's rotation histogram: keeps the matches whose angle difference falls in the
// three most populated of 30 bins. Returns the indices (into angle_differences) to drop.
[[nodiscard]] std::vector<std::size_t> inconsistent_rotations(
    const std::vector<float>& angle_differences_rad);

}  // namespace minemap::slam
