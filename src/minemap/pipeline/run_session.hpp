#pragma once
// The state of one run of the pipeline, fed one frame at a time in order: SLAM (threaded
// mapping), the per-keyframe dense clouds and the occupancy map that follow the poses. A
// recording (run.cpp) and a live camera (live_run.hpp) drive it the same way.

#include <deque>
#include <optional>

#include "minemap/pipeline/checkpoint.hpp"
#include "minemap/pipeline/dense_map.hpp"
#include "minemap/pipeline/frame_source.hpp"
#include "minemap/pipeline/pose_following_map.hpp"
#include "minemap/pipeline/run.hpp"
#include "minemap/pipeline/run_evaluation.hpp"
#include "minemap/pipeline/stage_timer.hpp"
#include "minemap/slam/system.hpp"

namespace minemap::pipeline {

class RunSession {
 public:
  // config and truth must outlive the session.
  RunSession(const RunConfig& config, const RunTruth& truth, StageTimer timer);
  // --resume: SLAM goes on from the checkpoint's state; its first frames_done frames are
  // replayed (replay()) before process() takes the rest.
  RunSession(const RunConfig& config, const RunTruth& truth, LoadedCheckpoint checkpoint);

  [[nodiscard]] bool replaying() const { return frames_done_ < replay_until_; }
  [[nodiscard]] std::size_t frames_done() const { return frames_done_; }
  [[nodiscard]] int resumes() const { return resumes_; }
  [[nodiscard]] double wall_before_s() const { return wall_before_s_; }
  // A frame the checkpoint's SLAM state already holds: to the dense and occupancy stages
  // with its saved anchor, as process() handed it to them before the interruption (the same
  // frames in the same order, so the same keyframe clouds and occupancy frames).
  void replay(SourcedFrame sourced);
  // Offline runs: true when SLAM has made checkpoint_every_keyframes keyframes since the last.
  [[nodiscard]] bool checkpoint_due() const;
  // SLAM's state (the threaded mode pauses for the keyframe in hand), the run's own state
  // and the trajectories so far, each written atomically into config.out.
  void checkpoint(const nlohmann::json& fingerprint, double wall_s);

  // One frame through SLAM, then the frames whose keyframe is known to the dense and
  // occupancy stages. Returns SLAM's report of the frame.
  slam::FrameReport process(SourcedFrame sourced);
  // The end of the run: SLAM finishes (threaded: the queued keyframes are mapped), the last
  // frames are placed and the occupancy map is re-placed with the final poses.
  void finish();

  // A keyframe's pose in the map's world frame (nullopt before the map's first keyframe).
  [[nodiscard]] KeyframePoses poses() const;
  [[nodiscard]] Trajectory trajectory() const { return in_world(slam_.trajectory()); }
  [[nodiscard]] Trajectory keyframe_trajectory() const {
    return in_world(slam_.keyframe_trajectory());
  }
  // The world pose of SLAM's frame anchor (slam().anchors()[index]), once its keyframe is
  // mapped.
  [[nodiscard]] std::optional<Rigid3d> world_from_camera(std::size_t anchor) const;

  [[nodiscard]] const slam::SlamSystem& slam() const { return slam_; }
  [[nodiscard]] const DenseMap& dense() const { return dense_; }
  [[nodiscard]] const PoseFollowingMap& occupancy() const { return occupancy_; }
  // With config.occupancy.occupancy.track_changes: the occupancy map's changed voxels since
  // the last call (for the live feasible domain).
  [[nodiscard]] std::vector<occupancy::VoxelKey> take_occupancy_changes() {
    return occupancy_.take_changes();
  }
  StageTimer& timer() { return timer_; }
  // The SLAM configuration a run uses: config.slam with the rig's stereo weight and rolling
  // shutter, and with --realtime no waiting for local mapping to go idle.
  static slam::SlamConfig slam_config(const RunConfig& config);
  // The occupancy map's configuration: config.occupancy, and with --realtime at most
  // kRealtimeFramesPerUpdate frames of work per frame (PoseFollowingConfig).
  static PoseFollowingConfig occupancy_config(const RunConfig& config);
  static constexpr std::size_t kRealtimeFramesPerUpdate = 4;
  [[nodiscard]] std::size_t lost() const { return lost_; }
  [[nodiscard]] const std::vector<double>& late_ms() const { return late_ms_; }
  // Realtime: frames whose occupancy update was left to a later frame (RunConfig).
  [[nodiscard]] std::size_t occupancy_deferred() const { return occupancy_deferred_; }

 private:
  // A tracked frame whose keyframe is not known yet (threaded mapping) or not handled yet.
  struct PendingFrame {
    std::size_t report = 0;  // index into SlamSystem::reports()
    std::size_t anchor = 0;  // index into SlamSystem::anchors()
    double timestamp_s = 0.0;
    cv::Mat depth_m;  // filtered
    cv::Mat rgb;
  };

  [[nodiscard]] Rigid3d start_pose(double timestamp_s) const;
  [[nodiscard]] Trajectory in_world(Trajectory t) const;
  // Hands the tracked frames whose keyframe is known to the dense and occupancy stages, in
  // frame order.
  void place_pending(StageTimer& timer);
  void update_occupancy(StageTimer& timer);
  [[nodiscard]] std::int64_t newest_keyframe() const;

  const RunConfig& config_;
  const RunTruth& truth_;
  StageTimer timer_;
  slam::SlamSystem slam_;
  DenseMap dense_;
  PoseFollowingMap occupancy_;
  std::deque<PendingFrame> pending_;
  std::optional<Rigid3d> world_from_slam_;
  int frames_since_occupancy_ = 0;
  std::size_t lost_ = 0;
  std::vector<double> late_ms_;
  std::size_t occupancy_deferred_ = 0;
  int deferred_in_row_ = 0;
  std::size_t frames_done_ = 0;
  std::int64_t last_checkpoint_keyframe_ = -1;
  // --resume
  std::size_t replay_until_ = 0, replay_anchor_ = 0;
  StageTimer replay_timer_;  // the replay's own work, kept out of the run's stage timings
  int resumes_ = 0;
  double wall_before_s_ = 0.0;
};

}  // namespace minemap::pipeline
