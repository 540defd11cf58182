#pragma once
// Tracking: the pose of each new frame against the map. Reads top to bottom in track():
// motion model (or reference keyframe) -> relocalization when both fail -> local map ->
// keyframe decision.

#include <functional>
#include <optional>
#include <vector>

#include "minemap/slam/frame.hpp"
#include "minemap/slam/map_store.hpp"
#include "minemap/slam/matcher.hpp"
#include "minemap/slam/pose_optimizer.hpp"
#include "minemap/slam/relocalization.hpp"

namespace minemap::slam {

struct TrackingConfig {
  ProjectionSearchConfig projection;
  DescriptorMatchConfig descriptor;
  PoseOptimizerConfig pose;
  RelocalizationConfig relocalization;
  double motion_radius_px = 7.0;     // ORB-SLAM's window for stereo/RGB-D
  double local_map_radius_px = 3.0;  // 5 right after a relocalization
  int min_motion_matches = 20;
  int min_reference_matches = 15;
  int min_pose_inliers = 10;
  int min_local_map_inliers = 30;
  int min_inliers_after_relocalization = 50;
  std::size_t recent_relocalization_frames = 30;
  std::size_t max_local_keyframes = 80;
  // Local map: when fewer than this share of the matches are inliers of the optimized pose,
  // search again from that pose (0: never).
  double research_inlier_ratio = 0.5;
  // Keyframe decision (ORB-SLAM, RGB-D): few tracked points relative to the reference
  // keyframe, or too few close points tracked while many are visible.
  std::size_t max_frames_between_keyframes = 30;
  // Frames after a keyframe during which local mapping counts as busy (ORB-SLAM's c1b fails
  // in its threaded mode while mapping runs); then only a frame tracking fewer than
  // busy_reference_ratio x the reference keyframe's points makes one. 0: always idle. The
  // default keeps the single-threaded mode at ORB-SLAM's threaded pace, which a dusty roadway
  // needs (else nearly every frame becomes a keyframe and the map fills with dust).
  std::size_t min_frames_between_keyframes = 5;
  double busy_reference_ratio = 0.25;
  // A frame that turned more than this since the previous one is motion-blurred and its depth
  // (taken apart from colour) misregistered: it only makes a keyframe when tracking is
  // critical (as busy mapping above); the next slower frame makes it instead. 0: no limit.
  double max_keyframe_rotation_deg = 3.0;
  // Rolling shutter: when the turn tracking measured differs from the motion model's by more
  // than this, the frame is rebuilt for the measured turn and its pose optimized again.
  double rebuild_turn_difference_deg = 0.1;
  // Relocalization may not put the camera farther from its last tracked pose than it can
  // have gone since: max_speed_mps x the time lost + relocalization_slack_m, and likewise
  // max_turn_rate_deg_s and relocalization_slack_deg for its orientation. A roadway's steel sets
  // every metre let a view some metres on match as well as the true one: one such
  // relocalization, 24 m back after 2.4 s lost, bent a whole run (docs/slam.md,
  // "Relocalization"). A mining vehicle moves at most 6 m/s (LHDs about 20 km/h); a frame after
  // loading a map has no last pose and no bound. 0 for the speed: no bound.
  double max_speed_mps = 6.0;
  double relocalization_slack_m = 1.0;
  double max_turn_rate_deg_s = 180.0;
  double relocalization_slack_deg = 30.0;
  double reference_ratio = 0.75;
  int close_tracked_below = 100;
  int close_untracked_above = 70;
};

enum class TrackingState { kNotInitialized, kTracked, kRelocalized, kLost };
[[nodiscard]] const char* to_string(TrackingState state);

struct StageTimes {
  double extraction_ms = 0.0;
  double frame_to_frame_ms = 0.0;  // motion model or reference keyframe
  double relocalization_ms = 0.0;
  double local_map_ms = 0.0;
  double local_mapping_ms = 0.0;
};

// Rebuilds the frame's keypoints for a given frame-to-frame turn (current_from_last): the
// rolling-shutter correction of make_frame with the turn tracking measured. Same keypoints,
// in the same order; only their corrected pixels and depths change.
using FrameRebuilder = std::function<Frame(const Eigen::Quaterniond& turn_per_interval)>;

struct TrackingResult {
  TrackingState state = TrackingState::kLost;
  std::optional<Frame> rebuilt;  // the frame rebuilt for the measured turn, when it was
  Rigid3d camera_from_world;
  std::vector<MapPointId> matches;  // per feature, inliers only
  int inliers = 0;
  KeyFrameId reference_keyframe = kNoId;
  bool needs_keyframe = false;
  // Verified relocalizations refused because they lay beyond TrackingConfig's bound.
  int relocalizations_refused = 0;
  double refused_distance_m = 0.0;  // of the first refused, from the last tracked pose
  StageTimes times;
};

class Tracker {
 public:
  Tracker(TrackingConfig config, RgbdCamera camera) : config_(config), camera_(std::move(camera)) {}

  // map is read, and its points' visible/found counters are updated. index, when given,
  // supplies relocalization candidates (else every keyframe is tried).
  // rebuild, when given, redoes the rolling-shutter correction (FrameRebuilder).
  [[nodiscard]] TrackingResult track(const Frame& frame, MapStore& map,
                                     const KeyframeIndex* index = nullptr,
                                     const FrameRebuilder& rebuild = {});
  struct Motion {
    Rigid3d current_from_last;  // the constant-velocity model, per frame interval
    double last_timestamp_s = 0.0;
  };
  // The motion model while tracking; nullopt before two frames are tracked or when lost.
  [[nodiscard]] std::optional<Motion> motion() const;
  // After local mapping has processed the keyframe made from the last tracked frame (or,
  // in the threaded mode, from an earlier one: then only the reference keyframe changes).
  void keyframe_inserted(const MapStore& map, KeyFrameId keyframe);
  [[nodiscard]] KeyFrameId reference_keyframe() const { return reference_keyframe_; }
  // The map moved under tracking (a loop closure in the threaded mode): the last frame's pose
  // becomes camera_from_world x world_before_from_world_after.
  void move_last_frame(const Rigid3d& world_before_from_world_after) {
    if (last_) last_->camera_from_world = last_->camera_from_world * world_before_from_world_after;
    if (last_seen_) {
      last_seen_->camera_from_world = last_seen_->camera_from_world * world_before_from_world_after;
    }
  }

  // What tracking carries from one frame to the next, for saving and restoring it
  // (slam/map_file.hpp).
  struct LastFrame {
    Frame frame;
    Rigid3d camera_from_world;
    std::vector<MapPointId> matches;
  };
  struct State {
    std::optional<LastFrame> last;
    std::optional<Rigid3d> velocity;  // current_from_last
    KeyFrameId reference_keyframe = kNoId;
    std::size_t last_keyframe_frame = 0;
    std::optional<std::size_t> last_relocalization_frame;
  };
  [[nodiscard]] State state() const;
  // The caller has checked the state (map_file.cpp does) and rebuilt the frame's grid.
  void restore(State state);

 private:
  [[nodiscard]] std::optional<PoseEstimate> track_motion_model(const Frame& frame,
                                                               const MapStore& map) const;
  [[nodiscard]] std::optional<PoseEstimate> track_reference_keyframe(const Frame& frame,
                                                                     const MapStore& map) const;
  [[nodiscard]] std::optional<PoseEstimate> track_local_map(const Frame& frame, MapStore& map,
                                                            PoseEstimate estimate,
                                                            bool relocalized) const;
  [[nodiscard]] std::optional<PoseEstimate> optimize(const Frame& frame, const MapStore& map,
                                                     std::vector<MapPointId> matches,
                                                     const Rigid3d& initial, int min_inliers) const;
  // The frame rebuilt for the turn the estimate implies and the pose optimized on it, when
  // that turn differs from the motion model's (rolling shutter).
  [[nodiscard]] std::optional<std::pair<Frame, PoseEstimate>> rebuild_for_measured_turn(
      const Frame& frame, const MapStore& map, const PoseEstimate& estimate,
      const FrameRebuilder& rebuild) const;
  [[nodiscard]] std::vector<KeyFrameId> local_keyframes(
      const MapStore& map, const std::vector<MapPointId>& matches) const;
  [[nodiscard]] bool needs_keyframe(const Frame& frame, const MapStore& map,
                                    const TrackingResult& result) const;
  // Where a relocalization of `frame` may put the camera (TrackingConfig::max_speed_mps).
  [[nodiscard]] std::optional<PoseBound> relocalization_bound(const Frame& frame) const;

  // The last tracked pose, kept while lost (last_ is not): the relocalization bound's centre.
  struct LastSeen {
    Rigid3d camera_from_world;
    double timestamp_s = 0.0;
  };

  TrackingConfig config_;
  RgbdCamera camera_;
  std::optional<LastFrame> last_;
  std::optional<LastSeen> last_seen_;
  std::optional<Rigid3d> velocity_;  // current_from_last
  KeyFrameId reference_keyframe_ = kNoId;
  std::size_t last_keyframe_frame_ = 0;
  std::optional<std::size_t> last_relocalization_frame_;
};

}  // namespace minemap::slam
