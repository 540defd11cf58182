#pragma once
// Loop closing for the RGB-D SLAM, after ORB-SLAM's (LoopClosing.cc) with a stricter,
// geometric consistency test, because a mine roadway repeats itself (steel sets every metre,
// the same rock everywhere) and a false loop bends the map and can put free space into rock.
//
// After local mapping has processed a keyframe:
//  1. detection: keyframes whose bag-of-words score beats the least score of the keyframe's
//     covisible neighbours, that are not covisible with it and are at least min_keyframe_gap
//     keyframes older, grouped with their covisible neighbours (the group's summed score at
//     least group_score_ratio of the best group's);
//  2. verification of each group's best keyframe: >= min_descriptor_matches descriptor matches,
//     an SE(3) from 3D-3D correspondences (RANSAC on three, Umeyama, inliers by reprojection
//     into both keyframes) with >= min_ransac_inliers inliers, refined by motion-only
//     optimization, then >= min_projection_inliers inliers after a projection search of the
//     loop keyframe's neighbourhood;
//  3. consistency: the same loop (overlapping groups, and corrections that agree to within
//     consistent_translation_m / consistent_rotation_deg) verified for `consistency`
//     consecutive keyframes;
//  4. correction: the keyframe and its covisible neighbours are moved by the verified pose,
//     their points with them; the loop's points are fused into them (the older loop points
//     win), the covisibility graph is updated and the new edges across the loop join the
//     spanning tree, earlier loop edges and strong covisibility edges (>= essential_min_weight)
//     in a pose graph (pose_graph.hpp) with the loop keyframe fixed; every point then follows
//     its reference keyframe.

#include <cstdint>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include "minemap/slam/frame.hpp"
#include "minemap/slam/keyframe_index.hpp"
#include "minemap/slam/map_store.hpp"
#include "minemap/slam/matcher.hpp"
#include "minemap/slam/pose_graph.hpp"
#include "minemap/slam/pose_optimizer.hpp"

namespace minemap::slam {

struct LoopClosingConfig {
  bool enabled = true;
  std::size_t min_keyframes = 12;        // in the map before detection starts
  KeyFrameId min_keyframe_gap = 30;      // candidates are at least this many keyframe ids older
  KeyFrameId keyframes_after_loop = 10;  // no detection for this many keyframes after a closure
  std::size_t group_neighbours = 10;
  double group_score_ratio = 0.75;
  std::size_t max_verified_candidates = 3;
  int consistency = 3;
  double consistent_translation_m = 0.3;
  double consistent_rotation_deg = 3.0;
  DescriptorMatchConfig descriptor{50, 0.75, true};
  int min_descriptor_matches = 20;
  int ransac_iterations = 300;
  double ransac_chi2 = 9.21;  // per keyframe, in pixels^2 x the octave's sigma^2
  int min_ransac_inliers = 15;
  std::size_t projection_neighbours = 20;  // of the loop keyframe, for the projection search
  double projection_radius_px = 10.0;
  int min_projection_inliers = 50;
  // Drift plausibility: a loop whose correction of the keyframe's pose exceeds what the SLAM's
  // own drift could have made over the path since the loop keyframe (along the keyframe chain)
  // is an alias (a mine repeats itself), not a loop. Measured drift: 0.2-0.5 % of the path
  // (docs/slam.md); these bounds allow several times that.
  double max_correction_m = 0.5;
  double max_correction_fraction = 0.02;  // of the path
  double max_correction_deg = 3.0;
  double max_correction_deg_per_m = 0.05;
  double fuse_radius_px = 4.0;
  int essential_min_weight = 100;
  PoseOptimizerConfig pose;
  PoseGraphConfig pose_graph;
  std::uint64_t seed = 11;
};

// A loop verified for one keyframe.
struct LoopVerification {
  KeyFrameId loop = kNoId;
  Rigid3d camera_from_world;        // the keyframe's pose in the loop's frame
  std::vector<MapPointId> matches;  // per feature of the keyframe: the loop-side point
  int descriptor_matches = 0;
  int ransac_inliers = 0;
  int inliers = 0;
  double path_m = 0.0;  // along the keyframes from the loop keyframe to this one
  double correction_m = 0.0, correction_deg = 0.0;  // of this keyframe's pose
};

struct KeyframeMove {
  KeyFrameId keyframe = kNoId;
  Rigid3d world_from_keyframe_before;
  Rigid3d world_from_keyframe_after;
};

// One loop closure, as published to the stages that follow the poses.
struct LoopClosure {
  KeyFrameId current = kNoId;
  KeyFrameId loop = kNoId;
  std::size_t frame_index = 0;       // the current keyframe's frame
  std::size_t loop_frame_index = 0;  // the loop keyframe's
  Rigid3d current_from_loop;         // as verified (camera frames of the two keyframes)
  LoopVerification verification;
  int fused_points = 0;
  int loop_edges = 0;
  double correction_m = 0.0;  // of the current keyframe
  double correction_deg = 0.0;
  std::vector<KeyframeMove> moved;  // every live keyframe whose pose changed
  double detection_ms = 0.0;        // of this keyframe (detection and verification)
  double correction_ms = 0.0;       // all of the correction, of which:
  double fusion_ms = 0.0;           // fusing the loop's points
  double pose_graph_ms = 0.0;       // the pose graph
  int pose_graph_keyframes = 0;
  int pose_graph_edges = 0;
};

// Detection statistics of one keyframe, for the logs and tests.
struct LoopDetection {
  std::size_t candidates = 0;
  std::size_t verified = 0;
  std::size_t implausible = 0;  // verified, but corrections beyond the drift bound
  int consistency = 0;          // of the loop being confirmed, 0 when none
  double ms = 0.0;
};

class LoopCloser {
 public:
  LoopCloser(LoopClosingConfig config, RgbdCamera camera)
      : config_(config), camera_(std::move(camera)) {}

  // After local mapping of `keyframe` (the index updated): detects, verifies and, once
  // consistent, corrects a loop. Returns the closure when one was made.
  std::optional<LoopClosure> process(MapStore& map, const KeyframeIndex& index,
                                     KeyFrameId keyframe);
  // process() in two steps (the threaded mode stops taking keyframes for the second): the
  // loop to correct, once it is verified for `consistency` keyframes in a row, then correct().
  std::optional<LoopVerification> detect_loop(const MapStore& map, const KeyframeIndex& index,
                                              KeyFrameId keyframe);

  [[nodiscard]] const LoopDetection& last_detection() const { return detection_; }
  [[nodiscard]] const std::vector<std::pair<KeyFrameId, KeyFrameId>>& loop_edges() const {
    return loop_edges_;
  }

  // What it carries from keyframe to keyframe, for the map file.
  struct State {
    std::vector<std::pair<KeyFrameId, KeyFrameId>> loop_edges;
    KeyFrameId last_loop_keyframe = kNoId;
    bool pending = false;  // a loop being confirmed:
    std::vector<KeyFrameId> pending_group;
    Rigid3d pending_correction;
    int pending_count = 0;
  };
  [[nodiscard]] State state() const;
  void restore(State state);

  // The steps, public for tests.
  [[nodiscard]] std::vector<KeyFrameId> detect(const MapStore& map, const KeyframeIndex& index,
                                               KeyFrameId keyframe) const;
  [[nodiscard]] std::optional<LoopVerification> verify(const MapStore& map, KeyFrameId keyframe,
                                                       KeyFrameId loop) const;
  LoopClosure correct(MapStore& map, KeyFrameId keyframe, const LoopVerification& verification);

 private:
  struct Pending {
    std::set<KeyFrameId> group;  // the loop keyframe and its covisible neighbours
    Rigid3d corrected_from_drifted;
    int count = 0;
  };
  [[nodiscard]] bool plausible(const LoopVerification& v) const;
  [[nodiscard]] bool continues(const Pending& pending, const MapStore& map, KeyFrameId keyframe,
                               const LoopVerification& v) const;

  LoopClosingConfig config_;
  RgbdCamera camera_;
  std::optional<Pending> pending_;
  KeyFrameId last_loop_keyframe_ = kNoId;
  std::vector<std::pair<KeyFrameId, KeyFrameId>> loop_edges_;  // of every closure so far
  LoopDetection detection_;
};

}  // namespace minemap::slam
