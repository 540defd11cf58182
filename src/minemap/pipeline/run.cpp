#include "minemap/pipeline/run.hpp"

#include <spdlog/spdlog.h>

#include <deque>
#include <functional>

#include "minemap/core/error.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/pipeline/checkpoint.hpp"
#include "minemap/pipeline/frame_source.hpp"
#include "minemap/pipeline/run_evaluation.hpp"
#include "minemap/pipeline/run_outputs.hpp"
#include "minemap/pipeline/stage_timer.hpp"
#include "minemap/pipeline/stereo_recording.hpp"

namespace minemap::pipeline {

namespace fs = std::filesystem;

Rigid3d level_camera_start() {
  Eigen::Matrix3d world_from_camera;
  world_from_camera << 0, 0, 1,  //
      -1, 0, 0,                  //
      0, -1, 0;
  return Rigid3d(Eigen::Quaterniond(world_from_camera), Eigen::Vector3d::Zero());
}

namespace {

// A tracked frame whose keyframe is not known yet (threaded mapping) or not handled yet.
struct PendingFrame {
  std::size_t report = 0;  // index into SlamSystem::reports()
  std::size_t anchor = 0;  // index into SlamSystem::anchors()
  double timestamp_s = 0.0;
  cv::Mat depth_m;  // filtered
  cv::Mat rgb;
};

// The run's state: every module by value, fed one frame at a time in order.
class Run {
 public:
  Run(const RunConfig& config, const RunTruth& truth, StageTimer timer)
      : config_(config),
        truth_(truth),
        timer_(std::move(timer)),
        slam_(config.rig.color_camera(), slam_config(config)),
        dense_(config.rig.depth_camera, config.dense),
        occupancy_(config.rig.depth_camera, config.occupancy) {}

  // --resume: SLAM goes on from the checkpoint's state; its first frames_done frames are
  // replayed (replay()) before process() takes the rest.
  Run(const RunConfig& config, const RunTruth& truth, LoadedCheckpoint checkpoint)
      : config_(config),
        truth_(truth),
        timer_(StageTimer::from_json(checkpoint.run.timer)),
        slam_(config.rig.color_camera(), slam_config(config), std::move(checkpoint.slam)),
        dense_(config.rig.depth_camera, config.dense),
        occupancy_(config.rig.depth_camera, config.occupancy),
        world_from_slam_(checkpoint.run.world_from_slam),
        replay_until_(checkpoint.run.frames_done),
        resumes_(checkpoint.run.resumes + 1),
        wall_before_s_(checkpoint.run.wall_s) {
    last_checkpoint_keyframe_ = newest_keyframe();
  }

  [[nodiscard]] bool replaying() const { return frames_done_ < replay_until_; }
  [[nodiscard]] std::size_t frames_done() const { return frames_done_; }
  [[nodiscard]] int resumes() const { return resumes_; }
  [[nodiscard]] double wall_before_s() const { return wall_before_s_; }

  // A frame the checkpoint's SLAM state already holds: to the dense and occupancy stages
  // with its saved anchor, as process() handed it to them before the interruption (the same
  // frames in the same order, so the same keyframe clouds and occupancy frames).
  void replay(SourcedFrame sourced) {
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

  // Offline runs: true when SLAM has made checkpoint_every_keyframes keyframes since the last.
  [[nodiscard]] bool checkpoint_due() const {
    return config_.checkpoint_every_keyframes > 0 && !config_.realtime && !replaying() &&
           newest_keyframe() >= last_checkpoint_keyframe_ +
                                    static_cast<std::int64_t>(config_.checkpoint_every_keyframes);
  }

  // SLAM's state (the threaded mode pauses for the keyframe in hand), the run's own state
  // and the trajectories so far, each written atomically.
  void checkpoint(const nlohmann::json& fingerprint, double wall_s) {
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

  void process(SourcedFrame sourced) {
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
    update_occupancy(timer_);
  }

  void finish() {
    timer_.time("slam finish", [&] {
      slam_.finish();
      return 0;
    });
    place_pending(timer_);
    timer_.time("occupancy finish", [&] { return occupancy_.finish(poses()); });
  }

  [[nodiscard]] KeyframePoses poses() const {
    return [this](std::int64_t id) -> std::optional<Rigid3d> {
      const std::optional<Rigid3d> pose = slam_.map().world_from_keyframe(id);
      if (!pose || !world_from_slam_) return std::nullopt;
      return *world_from_slam_ * *pose;
    };
  }
  [[nodiscard]] Trajectory trajectory() const { return in_world(slam_.trajectory()); }
  [[nodiscard]] Trajectory keyframe_trajectory() const {
    return in_world(slam_.keyframe_trajectory());
  }

  const slam::SlamSystem& slam() const { return slam_; }
  const DenseMap& dense() const { return dense_; }
  const PoseFollowingMap& occupancy() const { return occupancy_; }
  StageTimer& timer() { return timer_; }
  std::size_t lost() const { return lost_; }
  const std::vector<double>& late_ms() const { return late_ms_; }

 private:
  static slam::SlamConfig slam_config(const RunConfig& config) {
    slam::SlamConfig c = config.slam;
    c.rgbd.stereo_weight = slam::stereo_weight_for(config.rig.depth_synchronized);
    c.rolling_shutter_readout_s = config.rig.color_readout_s;
    return c;
  }

  Rigid3d start_pose(double timestamp_s) const {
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

  Trajectory in_world(Trajectory t) const {
    if (!world_from_slam_) return {};
    for (StampedPose& p : t) p.world_from_camera = *world_from_slam_ * p.world_from_camera;
    return t;
  }

  [[nodiscard]] std::int64_t newest_keyframe() const {
    const auto& keyframes = slam_.map().keyframes();
    return keyframes.empty() ? -1 : keyframes.rbegin()->first;
  }

  // Hands the tracked frames whose keyframe is known to the dense and occupancy stages, in
  // frame order.
  void place_pending(StageTimer& timer) {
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
      if (keyframe || ++frames_since_occupancy_ >= config_.occupancy_every) {
        frames_since_occupancy_ = 0;
        occupancy_.add_frame(f.depth_m, anchor.reference, anchor.keyframe_from_camera);
      }
      pending_.pop_front();
    }
  }

  void update_occupancy(StageTimer& timer) {
    if (newest_keyframe() < 0) return;
    timer.time("occupancy", [&] { return occupancy_.update(poses(), newest_keyframe()); });
  }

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
  std::size_t frames_done_ = 0;
  std::int64_t last_checkpoint_keyframe_ = -1;
  // --resume
  std::size_t replay_until_ = 0, replay_anchor_ = 0;
  StageTimer replay_timer_;  // the replay's own work, kept out of the run's stage timings
  int resumes_ = 0;
  double wall_before_s_ = 0.0;
};

void check_frame_size(const io::TumDataset& dataset, const io::RigConfig& rig) {
  const io::RgbdFrame first = dataset.load(0);
  const PinholeCamera& c = rig.color_camera();
  if (first.rgb.cols != c.width || first.rgb.rows != c.height) {
    throw InputError(dataset.rgb_path(0).string() + ": is " + std::to_string(first.rgb.cols) + "x" +
                     std::to_string(first.rgb.rows) + ", the camera is " + std::to_string(c.width) +
                     "x" + std::to_string(c.height));
  }
}

// Stereo recordings: the depth stage into out/stereo-depth first; the run's config then reads
// that folder with the depth camera the stage wrote.
RunConfig with_stereo_depth(const RunConfig& config, StageTimer& timer) {
  const fs::path depth_folder = config.out / "stereo-depth";
  RunConfig rgbd = config;
  rgbd.dataset = depth_folder;
  rgbd.stereo = false;
  if (config.resume) {
    // A checkpoint exists only after the depth stage has written the whole folder.
    spdlog::info("run: resuming on the depth of the interrupted run, {}", depth_folder.string());
    rgbd.rig = io::read_rig_config(depth_folder / "camera.yaml");
    return rgbd;
  }
  StereoRecordingConfig stereo;
  stereo.left = config.dataset / "left";
  stereo.right = config.dataset / "right";
  if (fs::exists(config.dataset / "left.txt")) stereo.times = config.dataset / "left.txt";
  stereo.rig = config.rig;
  stereo.stereo = config.stereo_depth;
  stereo.out = depth_folder;
  const StereoRecordingResult r =
      timer.time("stereo depth", [&] { return stereo_to_rgbd(stereo); });
  spdlog::info("run: depth of {} stereo pairs ({:.1f} % valid pixels, {:.1f} frames/s) -> {}",
               r.frames, 100.0 * r.valid_fraction, static_cast<double>(r.frames) / r.seconds,
               stereo.out.string());
  rgbd.rig = io::read_rig_config(stereo.out / "camera.yaml");
  return rgbd;
}

// What a checkpoint's run was asked to do: --resume goes on only with the same.
nlohmann::json fingerprint(const RunConfig& c, std::size_t dataset_frames) {
  return {{"dataset", fs::absolute(c.dataset).lexically_normal().string()},
          {"dataset_frames", dataset_frames},
          {"max_frames", c.max_frames},
          {"stereo", c.stereo},
          {"depth_filters", c.filters.size()},
          {"threaded", c.slam.threaded},
          {"loop_closing", c.slam.loop_closing.enabled},
          {"occupancy_every", c.occupancy_every},
          {"resolution_m", c.occupancy.occupancy.resolution_m},
          {"camera_fx", c.rig.color_camera().fx},
          {"camera_width", c.rig.color_camera().width}};
}

std::optional<Trajectory> groundtruth_of(const fs::path& folder) {
  if (!fs::exists(folder / "groundtruth.txt")) return std::nullopt;
  return io::read_tum_trajectory(folder / "groundtruth.txt");
}

// Everything that can be checked before the long run is, before anything is written; then
// the folder is prepared, or (--resume) its checkpoint read and checked against the options.
std::optional<LoadedCheckpoint> check_and_prepare(const RunConfig& requested) {
  if (requested.vehicle) requested.vehicle->validate();
  if (requested.stereo && !requested.rig.stereo) {
    throw InputError(requested.dataset.string() +
                     ": --stereo needs a rig with its stereo pair (key 'stereo')");
  }
  if (requested.resume && requested.realtime) {
    throw InputError(requested.out.string() +
                     ": --resume goes on offline (a realtime run writes no checkpoints)");
  }
  std::size_t recorded_frames = 0;
  if (!requested.stereo) {
    const io::TumDataset d =
        io::TumDataset::open(requested.dataset, {0.02, requested.rig.depth_scale});
    check_frame_size(d, requested.rig);
    recorded_frames = d.size();
  }
  std::optional<LoadedCheckpoint> checkpoint;
  if (requested.resume) {
    checkpoint = read_checkpoint(requested.out);
    if (!requested.stereo) {
      check_fingerprint(requested.out, checkpoint->run.fingerprint,
                        fingerprint(requested, recorded_frames));
    }
  } else {
    prepare_run_folder(requested.out, requested.force);
  }
  return checkpoint;
}

// The frame loop: the checkpoint's frames replayed (--resume), then every other frame
// through the run, with checkpoints as they fall due.
void drive(Run& run, FrameSource& source, const nlohmann::json& fingerprint,
           const std::function<double()>& elapsed_s) {
  const auto start = StageTimer::Clock::now();
  while (std::optional<SourcedFrame> frame = source.next()) {
    if (run.replaying()) {
      run.replay(std::move(*frame));
      if (!run.replaying()) {
        const double replay_s =
            std::chrono::duration<double>(StageTimer::Clock::now() - start).count();
        run.timer().add_once("resume replay", replay_s);
        spdlog::info("run: {} frames replayed in {:.1f} s; SLAM goes on", run.frames_done(),
                     replay_s);
      }
      continue;
    }
    run.process(std::move(*frame));
    if (run.checkpoint_due()) run.checkpoint(fingerprint, elapsed_s());
    if (run.frames_done() % 100 == 0) {
      spdlog::info("run: frame {}/{}, {} keyframes, {} occupancy frames", run.frames_done(),
                   source.frames(), run.slam().map().keyframes().size(), run.occupancy().frames());
    }
  }
  if (run.replaying()) {
    throw InputError("the checkpoint holds more frames than the recording gives (" +
                     std::to_string(run.frames_done()) + " read)");
  }
}

}  // namespace

RunResult run_recording(const RunConfig& requested) {
  const auto start = StageTimer::Clock::now();
  std::optional<LoadedCheckpoint> checkpoint = check_and_prepare(requested);
  StageTimer timer;
  const RunConfig config = requested.stereo ? with_stereo_depth(requested, timer) : requested;
  const io::TumDataset dataset =
      io::TumDataset::open(config.dataset, {0.02, config.rig.depth_scale});
  const nlohmann::json run_fingerprint = fingerprint(requested, dataset.size());
  if (checkpoint && requested.stereo) {
    check_fingerprint(requested.out, checkpoint->run.fingerprint, run_fingerprint);
  }
  const RunTruth truth = load_run_truth(requested.dataset, groundtruth_of(requested.dataset));
  spdlog::info("run: {} frames of {} -> {}{}", dataset.size(), config.dataset.string(),
               config.out.string(),
               truth.has_world()           ? " (simulated world: scored against it)"
               : truth.groundtruth.empty() ? ""
                                           : " (ground truth: scored against it)");

  if (checkpoint) {
    spdlog::info(
        "run: resuming after frame {} of the checkpoint ({} keyframes); its frames "
        "are replayed through the depth filters, dense and occupancy stages first",
        checkpoint->run.frames_done, checkpoint->slam.map.keyframes.size());
  }
  Run run = checkpoint ? Run(config, truth, std::move(*checkpoint))
                       : Run(config, truth, std::move(timer));
  FrameSource source(dataset, {config.realtime, 3, config.max_frames}, config.filters);
  const auto elapsed_s = [&] {
    return run.wall_before_s() +
           std::chrono::duration<double>(StageTimer::Clock::now() - start).count();
  };
  drive(run, source, run_fingerprint, elapsed_s);
  run.finish();
  RunInputs inputs{config, truth, dataset, run.frames_done(), source.dropped(), elapsed_s()};
  inputs.resumes = run.resumes();
  RunResult result = write_run_outputs(
      inputs,
      RunProducts{run.slam(), run.dense(), run.occupancy(), run.trajectory(),
                  run.keyframe_trajectory(), run.poses(), run.lost(), run.late_ms()},
      run.timer());
  // Every output is complete: the checkpoint is no longer needed.
  std::error_code ignored;
  fs::remove_all(checkpoint_folder(config.out), ignored);
  return result;
}

}  // namespace minemap::pipeline
