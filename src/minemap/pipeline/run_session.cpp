#include "minemap/pipeline/run_session.hpp"

#include <spdlog/spdlog.h>

#include "minemap/io/trajectory_io.hpp"

namespace minemap::pipeline {

RunSession::RunSession(const RunConfig& config, const RunTruth& truth, StageTimer timer)
    : config_(config),
      truth_(truth),
      timer_(std::move(timer)),
      slam_(config.rig.color_camera(), slam_config(config)),
      dense_(config.rig.depth_camera, config.dense),
      occupancy_(config.rig.depth_camera, occupancy_config(config)) {}

RunSession::RunSession(const RunConfig& config, const RunTruth& truth, LoadedCheckpoint checkpoint)
    : config_(config),
      truth_(truth),
      timer_(StageTimer::from_json(checkpoint.run.timer)),
      slam_(config.rig.color_camera(), slam_config(config), std::move(checkpoint.slam)),
      dense_(config.rig.depth_camera, config.dense),
      occupancy_(config.rig.depth_camera, occupancy_config(config)),
      world_from_slam_(checkpoint.run.world_from_slam),
      replay_until_(checkpoint.run.frames_done),
      resumes_(checkpoint.run.resumes + 1),
      wall_before_s_(checkpoint.run.wall_s) {
  last_checkpoint_keyframe_ = newest_keyframe();
}

void RunSession::replay(SourcedFrame sourced) {
  const std::size_t report = frames_done_++;
  const slam::FrameReport& r = slam_.reports()[report];
  if (r.state == slam::TrackingState::kLost) ++lost_;
  const auto& anchors = slam_.anchors();
  if (replay_anchor_ < anchors.size() && anchors[replay_anchor_].timestamp_s == r.timestamp_s) {
    pending_.push_back(
        {report, replay_anchor_++, r.timestamp_s, sourced.filtered_depth, sourced.frame.rgb});
  }
  place_pending(replay_timer_);
  update_occupancy(replay_timer_);
}

bool RunSession::checkpoint_due() const {
  return config_.checkpoint_every_keyframes > 0 && !config_.realtime && !replaying() &&
         newest_keyframe() >= last_checkpoint_keyframe_ +
                                  static_cast<std::int64_t>(config_.checkpoint_every_keyframes);
}

void RunSession::checkpoint(const nlohmann::json& fingerprint, double wall_s) {
  const auto start = StageTimer::Clock::now();
  const slam::SlamState state = slam_.checkpoint();
  place_pending(timer_);  // every frame's keyframe is known now
  last_checkpoint_keyframe_ = newest_keyframe();
  write_checkpoint(
      config_.out,
      {fingerprint, frames_done_, world_from_slam_, wall_s, timer_.to_json(), resumes_}, state);
  io::write_tum_trajectory(config_.out / "trajectory.txt", trajectory());
  io::write_tum_trajectory(config_.out / "keyframes.txt", keyframe_trajectory());
  timer_.add("checkpoint", StageTimer::Clock::now() - start);
  spdlog::info("run: checkpoint at frame {} ({} keyframes) -> {}", frames_done_,
               slam_.map().keyframes().size(), checkpoint_folder(config_.out).string());
}

slam::FrameReport RunSession::process(SourcedFrame sourced) {
  // Filtered on the loader thread (FrameSource), overlapping with tracking.
  timer_.add("depth filters", std::chrono::duration_cast<StageTimer::Clock::duration>(
                                  std::chrono::duration<double, std::milli>(sourced.filter_ms)));
  const cv::Mat& filtered = sourced.filtered_depth;
  const std::size_t anchors_before = slam_.anchors().size();
  const slam::FrameReport report =
      timer_.time("slam", [&] { return slam_.process(sourced.frame); });
  ++frames_done_;
  if (report.state == slam::TrackingState::kLost) ++lost_;
  if (slam_.anchors().size() > anchors_before) {
    if (!world_from_slam_) world_from_slam_ = start_pose(report.timestamp_s);
    pending_.push_back({slam_.reports().size() - 1, anchors_before, report.timestamp_s, filtered,
                        sourced.frame.rgb});
  }
  if (sourced.late_ms > 0.0) late_ms_.push_back(sourced.late_ms);
  place_pending(timer_);
  if (config_.realtime_defer_late_ms > 0.0 && sourced.late_ms > config_.realtime_defer_late_ms &&
      deferred_in_row_ < config_.realtime_max_deferred) {
    ++deferred_in_row_;
    ++occupancy_deferred_;
  } else {
    deferred_in_row_ = 0;
    update_occupancy(timer_);
  }
  return report;
}

void RunSession::finish() {
  timer_.time("slam finish", [&] {
    slam_.finish();
    return 0;
  });
  place_pending(timer_);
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
  // A live camera does not wait: with --realtime, a keyframe queues behind the one being mapped
  // (ORB-SLAM's policy) instead of tracking waiting for mapping to go idle, which overflowed the
  // camera queue (docs/run.md, Real time). Offline runs keep waiting, so that mapping is never
  // more than one keyframe behind.
  if (config.realtime) c.mapping_stage.wait_for_idle = false;
  return c;
}

PoseFollowingConfig RunSession::occupancy_config(const RunConfig& config) {
  PoseFollowingConfig c = config.occupancy;
  // A live camera does not wait for a re-placement of 40-70 frames (1-2 s at once): it is
  // spread over the next frames, as is the placing of frames that settle together.
  if (config.realtime) c.max_frames_per_update = kRealtimeFramesPerUpdate;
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

std::int64_t RunSession::newest_keyframe() const {
  const auto& keyframes = slam_.map().keyframes();
  return keyframes.empty() ? -1 : keyframes.rbegin()->first;
}

void RunSession::place_pending(StageTimer& timer) {
  while (!pending_.empty()) {
    PendingFrame& f = pending_.front();
    const slam::SlamSystem::FrameAnchor& anchor = slam_.anchors()[f.anchor];
    if (anchor.reference == slam::kNoId) return;
    const bool keyframe = slam_.reports()[f.report].new_keyframe == anchor.reference;
    if (keyframe) {
      timer.time("dense clouds", [&] {
        dense_.add_keyframe(anchor.reference, f.timestamp_s, f.depth_m, f.rgb);
        return 0;
      });
    }
    const bool certain = slam_.reports()[f.report].inliers >= config_.occupancy_min_inliers;
    if (certain && (keyframe || ++frames_since_occupancy_ >= config_.occupancy_every)) {
      frames_since_occupancy_ = 0;
      occupancy_.add_frame(f.depth_m, anchor.reference, anchor.keyframe_from_camera);
    }
    pending_.pop_front();
  }
}

void RunSession::update_occupancy(StageTimer& timer) {
  if (newest_keyframe() < 0) return;
  timer.time("occupancy", [&] { return occupancy_.update(poses(), newest_keyframe()); });
}

}  // namespace minemap::pipeline
