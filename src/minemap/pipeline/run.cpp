#include "minemap/pipeline/run.hpp"

#include <spdlog/spdlog.h>

#include "minemap/core/error.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/pipeline/frame_source.hpp"
#include "minemap/pipeline/run_evaluation.hpp"
#include "minemap/pipeline/run_outputs.hpp"
#include "minemap/pipeline/run_session.hpp"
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

void check_frame_size(const io::RgbdRecording& recording, const io::RigConfig& rig) {
  const io::RgbdFrame first = recording.load(0);
  const PinholeCamera& c = rig.color_camera();
  if (first.rgb.cols != c.width || first.rgb.rows != c.height) {
    throw InputError(recording.frame_origin(0) + ": is " + std::to_string(first.rgb.cols) + "x" +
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

// The frame loop and the outputs, once the folder is prepared.
RunResult run_frames(const RunConfig& config, const io::RgbdRecording& recording,
                     const RunTruth& truth, StageTimer timer, StageTimer::Clock::time_point start) {
  spdlog::info("run: {} frames of {} -> {}{}", recording.size(), config.dataset.string(),
               config.out.string(),
               truth.has_world()           ? " (simulated world: scored against it)"
               : truth.groundtruth.empty() ? ""
                                           : " (ground truth: scored against it)");
  RunSession run(config, truth, std::move(timer));
  FrameSource source(recording, {config.realtime, 3, config.max_frames}, config.filters);
  std::size_t frames = 0;
  while (std::optional<SourcedFrame> frame = source.next()) {
    (void)run.process(std::move(*frame));
    if (++frames % 100 == 0) {
      spdlog::info("run: frame {}/{}, {} keyframes, {} occupancy frames", frames, source.frames(),
                   run.slam().map().keyframes().size(), run.occupancy().frames());
    }
  }
  run.finish();
  const double wall_s = std::chrono::duration<double>(StageTimer::Clock::now() - start).count();
  RunInputs inputs{config, truth, recording, frames, source.dropped(), wall_s};
  return write_run_outputs(
      inputs,
      RunProducts{run.slam(), run.dense(), run.occupancy(), run.trajectory(),
                  run.keyframe_trajectory(), run.poses(), run.lost(), run.late_ms()},
      run.timer());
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
  return run_frames(config, dataset, truth, std::move(timer), start);
}

RunResult run_recording(const RunConfig& config, const io::RgbdRecording& recording) {
  const auto start = StageTimer::Clock::now();
  if (config.vehicle) config.vehicle->validate();
  if (config.stereo) {
    throw InputError(recording.source().string() + ": --stereo needs a stereo folder");
  }
  check_frame_size(recording, config.rig);
  prepare_run_folder(config.out, config.force);
  const RunTruth truth = load_run_truth(recording.source(), recording.groundtruth());
  return run_frames(config, recording, truth, StageTimer{}, start);
}

}  // namespace minemap::pipeline
