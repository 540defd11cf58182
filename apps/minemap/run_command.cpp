// `minemap run`: a recording to the feasible domain in one pass (pipeline/run.hpp).

#include <memory>

#include "bag_support.hpp"
#include "cli_support.hpp"
#include "commands.hpp"
#include "minemap/io/vehicle_config.hpp"
#include "minemap/pipeline/run.hpp"

namespace minemap::app {

namespace {

struct RunOptions {
  std::string dataset, camera, vehicle, out;
  bool realtime = false, force = false, single_threaded = false, no_report = false;
  bool no_loop_closing = false;
  bool check_map = false, stereo = false, resume = false;
  std::size_t max_frames = 0;
  std::size_t checkpoint_every = pipeline::RunConfig{}.checkpoint_every_keyframes;
  int occupancy_every = 3;
  int occupancy_min_inliers = pipeline::RunConfig{}.occupancy_min_inliers;
  double resolution_m = 0.05;
  double edge_depth_jump = slam::RgbdCameraConfig{}.edge_depth_jump;
  double defer_occupancy_ms = pipeline::RunConfig{}.realtime_defer_late_ms;
  std::string filters = "default";
  BagOptions bag;  // --bag instead of --dataset
};

void run(const RunOptions& o) {
  pipeline::RunConfig config;
  OpenedRecording bag;
  if (o.bag.bag.empty()) {
    config.dataset = o.dataset;
    config.rig = recording_rig(o.camera, o.dataset);
  } else {
    bag = open_bag(o.bag, o.camera);
    config.dataset = o.bag.bag;
    config.rig = bag.rig;
  }
  config.out = o.out;
  config.force = o.force;
  config.realtime = o.realtime;
  config.realtime_defer_late_ms = o.defer_occupancy_ms;
  config.max_frames = o.max_frames;
  config.resume = o.resume;
  config.checkpoint_every_keyframes = o.checkpoint_every;
  if (o.filters == "none") config.filters.clear();
  config.slam.threaded = !o.single_threaded;
  config.slam.loop_closing.enabled = !o.no_loop_closing;
  config.slam.rgbd.edge_depth_jump = o.edge_depth_jump;
  config.occupancy_every = o.occupancy_every;
  config.occupancy_min_inliers = o.occupancy_min_inliers;
  config.occupancy.occupancy.resolution_m = o.resolution_m;
  config.dense.output_voxel_m = o.resolution_m;
  if (!o.vehicle.empty()) config.vehicle = io::read_vehicle_config(o.vehicle);
  config.write_report = !o.no_report;
  config.check_map = o.check_map;
  config.stereo = o.stereo;
  if (bag.recording) {
    (void)pipeline::run_recording(config, *bag.recording);
  } else {
    (void)pipeline::run_recording(config);
  }
}

}  // namespace

void add_run_command(CLI::App& root, Action& action) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* s = root.add_subcommand(
      "run",
      "A recording to the feasible domain in one pass: depth filters, SLAM, dense and "
      "occupancy mapping that follow the poses, the vehicle's feasible domain, evaluation "
      "against ground truth when the recording has it, and report.html");
  CLI::Option* dataset =
      s->add_option("--dataset", o->dataset,
                    std::string("TUM-layout RGB-D folder (as minemap sim writes)") +
                        (bags_supported() ? "; required unless --bag" : ""));
  add_bag_options(*s, o->bag, dataset);
  s->add_option("--camera", o->camera, camera_option_help());
  s->add_option("--vehicle", o->vehicle,
                "Vehicle file (YAML/JSON, docs/feasible.md); without it the feasible stage is "
                "skipped");
  s->add_option("--out", o->out, "Output folder")->required();
  CLI::Option* force =
      s->add_flag("--force", o->force,
                  "Write into a folder holding an earlier run: replaces only the run's own files "
                  "(trajectory.txt, keyframes.txt, dense.ply, map.mmap, map.bt, timings.json, "
                  "run.json, report.html, feasible/, stereo-depth/, checkpoint/)");
  s->add_flag("--realtime", o->realtime,
              "Frames at the pace of their time stamps, as from a live camera; frames the run "
              "is too late for are dropped and counted");
  s->add_flag("--resume", o->resume,
              "Go on from the checkpoint an interrupted run left in --out (give the same "
              "dataset and options); ends with the outputs of an uninterrupted run")
      ->excludes(force);
  s->add_option("--checkpoint-every", o->checkpoint_every,
                "Offline: a checkpoint each time SLAM has made this many more keyframes, into "
                "OUT/checkpoint/, with trajectory.txt and keyframes.txt so far (0: none)")
      ->capture_default_str();
  s->add_option("--max-frames", o->max_frames, "Stop after this many frames (0: all)")
      ->capture_default_str();
  s->add_option("--occupancy-min-inliers", o->occupancy_min_inliers,
                "Occupancy takes only frames tracked with at least this many inliers (0: all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  s->add_option("--occupancy-every", o->occupancy_every,
                "Integrate every keyframe and every n-th other tracked frame")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  s->add_option("--resolution", o->resolution_m, "Occupancy voxel and dense-cloud filter [m]")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 1.0));
  s->add_option("--filters", o->filters, "Depth filters: default (seed 3.2) | none")
      ->capture_default_str()
      ->check(CLI::IsMember({"default", "none"}));
  s->add_option("--defer-occupancy-after", o->defer_occupancy_ms,
                "With --realtime: a frame taken later than this [ms] leaves the occupancy "
                "update to a later frame (at most " +
                    std::to_string(pipeline::RunConfig{}.realtime_max_deferred) +
                    " in a row), so that tracking catches up instead of dropping frames (0: "
                    "never)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  s->add_flag("--no-loop-closing", o->no_loop_closing,
              "No loop detection or correction in SLAM (it is on by default)");
  s->add_option("--edge-depth-jump", o->edge_depth_jump,
                "SLAM: keypoints whose depths within 2 px differ by more than this share keep "
                "no depth (occluding edges; 0: off; as minemap slam, docs/slam.md)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  s->add_flag("--single-threaded", o->single_threaded,
              "Local mapping on the tracking thread (deterministic, slower)");
  s->add_flag("--stereo", o->stereo,
              "The dataset is a stereo recording (left/, right/, left.txt; camera.yaml with its "
              "stereo pair): depth from our stereo matcher first, into stereo-depth/");
  s->add_flag("--no-report", o->no_report, "Skip report.html");
  s->add_flag("--check-map", o->check_map,
              "Also build the occupancy map from scratch with the final poses and report the "
              "agreement (run.json map.agreement_with_scratch)");
  s->callback([o, &action] {
    require_recording(o->dataset, o->bag.bag, bags_supported());
    if (!o->bag.bag.empty() && o->stereo) {
      throw CLI::ValidationError("--stereo", "needs a stereo folder (--dataset), not --bag");
    }
    if (o->bag.bag.empty()) require_camera(o->camera, o->dataset);
    action = [o] { run(*o); };
  });
}

}  // namespace minemap::app
