#include "minemap/pipeline/run.hpp"

#include <spdlog/spdlog.h>

#include <deque>

#include "minemap/core/error.hpp"
#include "minemap/io/trajectory_io.hpp"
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

  void process(SourcedFrame sourced) {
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
  }

  void finish() {
    timer_.time("slam finish", [&] {
      slam_.finish();
      return 0;
    });
    place_pending();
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

  // Hands the tracked frames whose keyframe is known to the dense and occupancy stages, in
  // frame order.
  void place_pending() {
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

  void update_occupancy() {
    const auto& keyframes = slam_.map().keyframes();
    if (keyframes.empty()) return;
    timer_.time("occupancy", [&] { return occupancy_.update(poses(), keyframes.rbegin()->first); });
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
  StereoRecordingConfig stereo;
  stereo.left = config.dataset / "left";
  stereo.right = config.dataset / "right";
  if (fs::exists(config.dataset / "left.txt")) stereo.times = config.dataset / "left.txt";
  stereo.rig = config.rig;
  stereo.stereo = config.stereo_depth;
  stereo.out = config.out / "stereo-depth";
  const StereoRecordingResult r =
      timer.time("stereo depth", [&] { return stereo_to_rgbd(stereo); });
  spdlog::info("run: depth of {} stereo pairs ({:.1f} % valid pixels, {:.1f} frames/s) -> {}",
               r.frames, 100.0 * r.valid_fraction, static_cast<double>(r.frames) / r.seconds,
               stereo.out.string());
  RunConfig rgbd = config;
  rgbd.dataset = stereo.out;
  rgbd.rig = io::read_rig_config(stereo.out / "camera.yaml");
  rgbd.stereo = false;
  return rgbd;
}

std::optional<Trajectory> groundtruth_of(const fs::path& folder) {
  if (!fs::exists(folder / "groundtruth.txt")) return std::nullopt;
  return io::read_tum_trajectory(folder / "groundtruth.txt");
}

}  // namespace

RunResult run_recording(const RunConfig& requested) {
  const auto start = StageTimer::Clock::now();
  // Everything that can be checked before the long run is, before anything is written.
  if (requested.vehicle) requested.vehicle->validate();
  if (requested.stereo && !requested.rig.stereo) {
    throw InputError(requested.dataset.string() +
                     ": --stereo needs a rig with its stereo pair (key 'stereo')");
  }
  if (!requested.stereo) {
    check_frame_size(io::TumDataset::open(requested.dataset, {0.02, requested.rig.depth_scale}),
                     requested.rig);
  }
  prepare_run_folder(requested.out, requested.force);
  StageTimer timer;
  const RunConfig config = requested.stereo ? with_stereo_depth(requested, timer) : requested;
  const io::TumDataset dataset =
      io::TumDataset::open(config.dataset, {0.02, config.rig.depth_scale});
  const RunTruth truth = load_run_truth(requested.dataset, groundtruth_of(requested.dataset));
  spdlog::info("run: {} frames of {} -> {}{}", dataset.size(), config.dataset.string(),
               config.out.string(),
               truth.has_world()           ? " (simulated world: scored against it)"
               : truth.groundtruth.empty() ? ""
                                           : " (ground truth: scored against it)");

  Run run(config, truth, std::move(timer));
  FrameSource source(dataset, {config.realtime, 3, config.max_frames}, config.filters);
  std::size_t frames = 0;
  while (std::optional<SourcedFrame> frame = source.next()) {
    run.process(std::move(*frame));
    if (++frames % 100 == 0) {
      spdlog::info("run: frame {}/{}, {} keyframes, {} occupancy frames", frames, source.frames(),
                   run.slam().map().keyframes().size(), run.occupancy().frames());
    }
  }
  run.finish();
  const double wall_s = std::chrono::duration<double>(StageTimer::Clock::now() - start).count();
  RunInputs inputs{config, truth, dataset, frames, source.dropped(), wall_s};
  return write_run_outputs(
      inputs,
      RunProducts{run.slam(), run.dense(), run.occupancy(), run.trajectory(),
                  run.keyframe_trajectory(), run.poses(), run.lost(), run.late_ms()},
      run.timer());
}

}  // namespace minemap::pipeline
