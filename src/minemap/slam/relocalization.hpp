#pragma once
// Relocalization: when tracking is lost, the frame is matched by descriptor against
// candidate keyframes (the keyframe index's best once it is trained, every keyframe before
// that), and the pose of the best candidates is found by PnP RANSAC, refined by
// motion-only optimization and confirmed by a projection search of the candidate's points.

#include <optional>
#include <vector>

#include "minemap/slam/frame.hpp"
#include "minemap/slam/keyframe_index.hpp"
#include "minemap/slam/map_store.hpp"
#include "minemap/slam/matcher.hpp"
#include "minemap/slam/pose_optimizer.hpp"

namespace minemap::slam {

struct RelocalizationConfig {
  std::size_t index_candidates = 20;  // keyframes taken from the index for descriptor matching
  std::size_t max_candidates = 5;
  int min_candidate_matches = 15;
  int ransac_iterations = 300;
  double ransac_reprojection_px = 4.0;
  int min_pnp_inliers = 10;
  int min_inliers = 50;  // after the projection search, as ORB-SLAM
  double search_radius_px = 10.0;
};

struct PoseEstimate {
  Rigid3d camera_from_world;
  std::vector<MapPointId> matches;  // per feature, inliers only
  int inliers = 0;
  KeyFrameId keyframe = kNoId;  // the keyframe it was found against
};

// Pose of n >= 4 world points seen at undistorted pixels, by RANSAC over P3P
// hypotheses (OpenCV); nullopt when fewer than min_inliers agree.
struct PnpResult {
  Rigid3d camera_from_world;
  std::vector<bool> inlier;
  int inliers = 0;
};
[[nodiscard]] std::optional<PnpResult> solve_pnp_ransac(
    const std::vector<Eigen::Vector3d>& points_world, const std::vector<Eigen::Vector2d>& pixels,
    const RgbdCamera& camera, const RelocalizationConfig& config);

// Keyframes matched by descriptor against the frame, most matches first (ties in id
// order): the index's index_candidates best when it is given and trained, else every
// keyframe (brute force).
struct RelocalizationCandidate {
  KeyFrameId keyframe = kNoId;
  std::vector<MapPointId> matches;  // per frame feature
  int count = 0;
};
[[nodiscard]] std::vector<RelocalizationCandidate> relocalization_candidates(
    const Frame& frame, const MapStore& map, const KeyframeIndex* index,
    const RelocalizationConfig& config);

[[nodiscard]] std::optional<PoseEstimate> relocalize(const Frame& frame, const MapStore& map,
                                                     const RgbdCamera& camera,
                                                     const RelocalizationConfig& config,
                                                     const PoseOptimizerConfig& pose_config,
                                                     const KeyframeIndex* index = nullptr);

// Where the camera can be: within max_distance_m and max_angle_deg of camera_from_world (the
// last tracked pose, widened by how far the camera can have moved since; Tracker).
struct PoseBound {
  Rigid3d camera_from_world;
  double max_distance_m = 0.0;
  double max_angle_deg = 0.0;
  // Distance between the two camera centres.
  [[nodiscard]] double distance_m(const Rigid3d& camera_from_world) const;
  // That distance and the angle between the two orientations within the bound.
  [[nodiscard]] bool contains(const Rigid3d& camera_from_world) const;
};

struct Relocalization {
  std::optional<PoseEstimate> estimate;
  // Verified poses outside the bound, refused: in a roadway with a steel set every metre a
  // view N metres on can match as well as the true one (docs/slam.md, "Relocalization").
  int refused = 0;
  std::optional<PoseEstimate> first_refused;  // for the log
};

// relocalize, trying the next candidate when a verified pose lies outside `bound` (none:
// every pose is accepted).
[[nodiscard]] Relocalization relocalize_within(const Frame& frame, const MapStore& map,
                                               const RgbdCamera& camera,
                                               const RelocalizationConfig& config,
                                               const PoseOptimizerConfig& pose_config,
                                               const KeyframeIndex* index,
                                               const std::optional<PoseBound>& bound);

// Observations for the pose optimizer from matched map points.
[[nodiscard]] std::vector<PoseObservation> observations_of(const Frame& frame,
                                                           const std::vector<MapPointId>& matches,
                                                           const MapStore& map,
                                                           const RgbdCamera& camera,
                                                           std::vector<std::size_t>& features);

}  // namespace minemap::slam
