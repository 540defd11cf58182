#include "minemap/pipeline/run.hpp"

#include <spdlog/spdlog.h>

#include <functional>

#include "minemap/core/error.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/pipeline/checkpoint.hpp"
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

std::optional<Trajectory> groundtruth_of(const fs::path& folder) {
  if (!fs::exists(folder / "groundtruth.txt")) return std::nullopt;
  return io::read_tum_trajectory(folder / "groundtruth.txt");
}

// What a checkpoint's run was asked to do: --resume goes on only with the same.
nlohmann::json fingerprint(const RunConfig& c, const std::filesystem::path& source,
                           std::size_t frames) {
  return {{"dataset", fs::absolute(source).lexically_normal().string()},
          {"dataset_frames", frames},
          {"max_frames", c.max_frames},
          {"stereo", c.stereo},
          {"depth_filters", c.filters.size()},
          {"threaded", c.slam.threaded},
          {"loop_closing", c.slam.loop_closing.enabled},
          {"edge_depth_jump", c.slam.rgbd.edge_depth_jump},
          {"occupancy_every", c.occupancy_every},
          {"occupancy_min_inliers", c.occupancy_min_inliers},
          {"resolution_m", c.occupancy.occupancy.resolution_m},
          {"camera_fx", c.rig.color_camera().fx},
          {"camera_width", c.rig.color_camera().width}};
}

// --resume: the run folder's checkpoint, checked against what this run is asked to do.
LoadedCheckpoint checkpoint_for(const RunConfig& config, const nlohmann::json& wanted) {
  if (config.realtime) {
    throw InputError(config.out.string() +
                     ": --resume goes on offline (a realtime run writes no checkpoints)");
  }
  LoadedCheckpoint checkpoint = read_checkpoint(config.out);
  check_fingerprint(config.out, checkpoint.run.fingerprint, wanted);
  return checkpoint;
}

// The frame loop: the checkpoint's frames replayed (--resume), then every other frame
// through the run, with checkpoints as they fall due.
void drive(RunSession& run, FrameSource& source, const nlohmann::json& fingerprint,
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
    (void)run.process(std::move(*frame));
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

// The frame loop and the outputs, once the folder is prepared (or, resuming, its checkpoint
// read).
RunResult run_frames(const RunConfig& config, const io::RgbdRecording& recording,
                     const RunTruth& truth, StageTimer timer, StageTimer::Clock::time_point start,
                     const nlohmann::json& fingerprint,
                     std::optional<LoadedCheckpoint> checkpoint) {
  spdlog::info("run: {} frames of {} -> {}{}", recording.size(), config.dataset.string(),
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
  RunSession run = checkpoint ? RunSession(config, truth, std::move(*checkpoint))
                              : RunSession(config, truth, std::move(timer));
  FrameSource source(recording, {config.realtime, 3, config.max_frames}, config.filters);
  const auto elapsed_s = [&] {
    return run.wall_before_s() +
           std::chrono::duration<double>(StageTimer::Clock::now() - start).count();
  };
  drive(run, source, fingerprint, elapsed_s);
  run.finish();
  RunInputs inputs{config, truth, recording, run.frames_done(), source.dropped(), elapsed_s()};
  inputs.resumes = run.resumes();
  RunResult result =
      write_run_outputs(inputs,
                        RunProducts{run.slam(), run.dense(), run.occupancy(), run.trajectory(),
                                    run.keyframe_trajectory(), run.poses(), run.lost(),
                                    run.late_ms(), run.occupancy_deferred()},
                        run.timer());
  // Every output is complete: the checkpoint is no longer needed.
  std::error_code ignored;
  fs::remove_all(checkpoint_folder(config.out), ignored);
  return result;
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
  std::optional<LoadedCheckpoint> checkpoint;
  if (!requested.stereo) {
    const io::TumDataset dataset =
        io::TumDataset::open(requested.dataset, {0.02, requested.rig.depth_scale});
    check_frame_size(dataset, requested.rig);
    if (requested.resume) {
      checkpoint =
          checkpoint_for(requested, fingerprint(requested, requested.dataset, dataset.size()));
    }
  } else if (requested.resume) {
    // The stereo stage's folder is the recording the checkpoint counted.
    checkpoint = checkpoint_for(
        requested, fingerprint(requested, requested.dataset,
                               io::TumDataset::open(requested.out / "stereo-depth", {}).size()));
  }
  if (!requested.resume) prepare_run_folder(requested.out, requested.force);
  StageTimer timer;
  const RunConfig config = requested.stereo ? with_stereo_depth(requested, timer) : requested;
  const io::TumDataset dataset =
      io::TumDataset::open(config.dataset, {0.02, config.rig.depth_scale});
  const RunTruth truth = load_run_truth(requested.dataset, groundtruth_of(requested.dataset));
  return run_frames(config, dataset, truth, std::move(timer), start,
                    fingerprint(requested, requested.dataset, dataset.size()),
                    std::move(checkpoint));
}

RunResult run_recording(const RunConfig& config, const io::RgbdRecording& recording) {
  const auto start = StageTimer::Clock::now();
  if (config.vehicle) config.vehicle->validate();
  if (config.stereo) {
    throw InputError(recording.source().string() + ": --stereo needs a stereo folder");
  }
  check_frame_size(recording, config.rig);
  const nlohmann::json wanted = fingerprint(config, recording.source(), recording.size());
  std::optional<LoadedCheckpoint> checkpoint;
  if (config.resume) {
    checkpoint = checkpoint_for(config, wanted);
  } else {
    prepare_run_folder(config.out, config.force);
  }
  const RunTruth truth = load_run_truth(recording.source(), recording.groundtruth());
  return run_frames(config, recording, truth, StageTimer{}, start, wanted, std::move(checkpoint));
}

}  // namespace minemap::pipeline
