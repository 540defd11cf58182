#include "minemap/pipeline/run_session.hpp"

#include <spdlog/spdlog.h>

namespace minemap::pipeline {

RunSession::RunSession(const RunConfig& config, const RunTruth& truth, StageTimer timer)
    : config_(config),
      truth_(truth),
      timer_(std::move(timer)),
      slam_(config.rig.color_camera(), slam_config(config)),
      dense_(config.rig.depth_camera, config.dense),
      occupancy_(config.rig.depth_camera, config.occupancy) {}

slam::FrameReport RunSession::process(SourcedFrame sourced) {
  // Filtered on the loader thread (FrameSource), overlapping with tracking.
  timer_.add("depth filters", std::chrono::duration_cast<StageTimer::Clock::duration>(
                                  std::chrono::duration<double, std::milli>(sourced.filter_ms)));
  const cv::Mat& filtered = sourced.filtered_depth;
  const std::size_t anchors_before = slam_.anchors().size();
  const slam::FrameReport report =
      timer_.time("slam", [&] { return slam_.process(sourced.frame); });
  if (report.state == slam::TrackingState::kLost) ++lost_;
  if (slam_.anchors().size() > anchors_before) {
    if (!world_from_slam_) world_from_slam_ = start_pose(report.timestamp_s);
    pending_.push_back({slam_.reports().size() - 1, anchors_before, report.timestamp_s, filtered,
                        sourced.frame.rgb});
  }
  if (sourced.late_ms > 0.0) late_ms_.push_back(sourced.late_ms);
  place_pending();
  update_occupancy();
  return report;
}

void RunSession::finish() {
  timer_.time("slam finish", [&] {
    slam_.finish();
    return 0;
  });
  place_pending();
  timer_.time("occupancy finish", [&] { return occupancy_.finish(poses()); });
}

KeyframePoses RunSession::poses() const {
  return [this](std::int64_t id) -> std::optional<Rigid3d> {
    const std::optional<Rigid3d> pose = slam_.map().world_from_keyframe(id);
    if (!pose || !world_from_slam_) return std::nullopt;
    return *world_from_slam_ * *pose;
  };
}

std::optional<Rigid3d> RunSession::world_from_camera(std::size_t anchor) const {
  const slam::SlamSystem::FrameAnchor& a = slam_.anchors().at(anchor);
  if (a.reference == slam::kNoId) return std::nullopt;
  const std::optional<Rigid3d> keyframe = poses()(a.reference);
  if (!keyframe) return std::nullopt;
  return *keyframe * a.keyframe_from_camera;
}

slam::SlamConfig RunSession::slam_config(const RunConfig& config) {
  slam::SlamConfig c = config.slam;
  c.rgbd.stereo_weight = slam::stereo_weight_for(config.rig.depth_synchronized);
  c.rolling_shutter_readout_s = config.rig.color_readout_s;
  return c;
}

Rigid3d RunSession::start_pose(double timestamp_s) const {
  if (config_.world_from_start) return *config_.world_from_start;
  if (!truth_.groundtruth.empty()) {
    if (const auto pose = pose_at(truth_.groundtruth, timestamp_s, 0.02)) return *pose;
    spdlog::warn(
        "run: no ground-truth pose at the first tracked frame ({:.6f} s); the map "
        "starts from a level camera at the origin",
        timestamp_s);
  }
  return level_camera_start();
}

Trajectory RunSession::in_world(Trajectory t) const {
  if (!world_from_slam_) return {};
  for (StampedPose& p : t) p.world_from_camera = *world_from_slam_ * p.world_from_camera;
  return t;
}

void RunSession::place_pending() {
  while (!pending_.empty()) {
    PendingFrame& f = pending_.front();
    const slam::SlamSystem::FrameAnchor& anchor = slam_.anchors()[f.anchor];
    if (anchor.reference == slam::kNoId) return;
    const bool keyframe = slam_.reports()[f.report].new_keyframe == anchor.reference;
    if (keyframe) {
      timer_.time("dense clouds", [&] {
        dense_.add_keyframe(anchor.reference, f.timestamp_s, f.depth_m, f.rgb);
        return 0;
      });
    }
    if (keyframe || ++frames_since_occupancy_ >= config_.occupancy_every) {
      frames_since_occupancy_ = 0;
      occupancy_.add_frame(f.depth_m, anchor.reference, anchor.keyframe_from_camera);
    }
    pending_.pop_front();
  }
}

void RunSession::update_occupancy() {
  const auto& keyframes = slam_.map().keyframes();
  if (keyframes.empty()) return;
  timer_.time("occupancy", [&] { return occupancy_.update(poses(), keyframes.rbegin()->first); });
}

}  // namespace minemap::pipeline
