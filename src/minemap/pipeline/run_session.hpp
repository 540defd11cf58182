#pragma once
// The state of one run of the pipeline, fed one frame at a time in order: SLAM (threaded
// mapping), the per-keyframe dense clouds and the occupancy map that follow the poses. A
// recording (run.cpp) and a live camera (live_run.hpp) drive it the same way.

#include <deque>
#include <optional>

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
  StageTimer& timer() { return timer_; }
  [[nodiscard]] std::size_t lost() const { return lost_; }
  [[nodiscard]] const std::vector<double>& late_ms() const { return late_ms_; }

 private:
  // A tracked frame whose keyframe is not known yet (threaded mapping) or not handled yet.
  struct PendingFrame {
    std::size_t report = 0;  // index into SlamSystem::reports()
    std::size_t anchor = 0;  // index into SlamSystem::anchors()
    double timestamp_s = 0.0;
    cv::Mat depth_m;  // filtered
    cv::Mat rgb;
  };

  static slam::SlamConfig slam_config(const RunConfig& config);
  [[nodiscard]] Rigid3d start_pose(double timestamp_s) const;
  [[nodiscard]] Trajectory in_world(Trajectory t) const;
  // Hands the tracked frames whose keyframe is known to the dense and occupancy stages, in
  // frame order.
  void place_pending();
  void update_occupancy();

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
};

}  // namespace minemap::pipeline
