#pragma once
// `minemap run`: one pass from a recording to the feasible domain. Top to bottom:
//   frames (loader thread) -> depth filters -> SLAM (threaded mapping)
//   -> per-keyframe dense clouds (DenseMap, placed with current poses)
//   -> occupancy integrated as the run goes (PoseFollowingMap, re-placed when poses move)
//   -> feasible domain of the vehicle -> evaluation against ground truth -> files + report.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "minemap/depth/filters.hpp"
#include "minemap/depth/stereo_depth.hpp"
#include "minemap/feasible/domain.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/rgbd_recording.hpp"
#include "minemap/io/vehicle_config.hpp"
#include "minemap/pipeline/dense_map.hpp"
#include "minemap/pipeline/pose_following_map.hpp"
#include "minemap/slam/system.hpp"

namespace minemap::pipeline {

struct RunConfig {
  std::filesystem::path dataset;  // a TUM-layout RGB-D folder, or stereo (below)
  io::RigConfig rig;              // its camera (the caller resolves --camera / camera.yaml)
  // The dataset is a stereo recording (left/, right/, optional left.txt time list; rig with
  // its stereo pair): the depth stage writes stereo-depth/ in out first (depth from our SGM,
  // the rectified left image as colour), and the run goes on from there. Ground truth is
  // still the dataset's (groundtruth.txt: poses of the left camera).
  bool stereo = false;
  depth::StereoDepthConfig stereo_depth;
  std::filesystem::path out;
  bool force = false;     // write into a folder that holds an earlier run's files
  bool realtime = false;  // frames at the pace of their time stamps; late ones dropped
  std::size_t max_frames = 0;
  // Offline runs write a checkpoint (checkpoint.hpp) each time SLAM has made this many more
  // keyframes (0: never); realtime runs write none (the pause would drop frames).
  std::size_t checkpoint_every_keyframes = 50;
  // Go on from the checkpoint in out (same dataset and options, offline) instead of starting.
  bool resume = false;

  std::vector<depth::FilterStage> filters = depth::default_chain();
  slam::SlamConfig slam = threaded_slam();
  // Occupancy: every keyframe and every n-th other tracked frame, of those tracked with at least
  // occupancy_min_inliers inlier matches (0: all). A weakly tracked frame (the last ones before
  // tracking is lost, say) has the least certain pose, and a pose off along the view carves
  // free space into the rock it sees: such frames add to the dense cloud but not to the map.
  int occupancy_every = 3;
  int occupancy_min_inliers = 100;
  // Realtime: a frame taken more than realtime_defer_late_ms after it was due leaves the
  // occupancy update (integration and re-placement) to a later frame, at most
  // realtime_max_deferred frames in a row, so that tracking catches up with the camera
  // instead of dropping its frames. Nothing is lost: the frames stay queued in order.
  // 0: never deferred.
  double realtime_defer_late_ms = 33.0;
  int realtime_max_deferred = 15;
  PoseFollowingConfig occupancy;
  DenseMapConfig dense;
  std::optional<io::VehicleConfig> vehicle;  // the feasible stage runs with one
  feasible::DomainConfig domain;
  // The map's world frame (z up): the first tracked camera's pose in it. Default: the
  // ground truth's pose at that time when the recording has one, else a level camera
  // (optical axis horizontal: camera z -> world x, camera y -> world -z) at the origin.
  std::optional<Rigid3d> world_from_start;
  bool write_report = true;
  // Also build the occupancy map from scratch with the final poses and report how far the
  // run's map agrees with it (run.json map.agreement_with_scratch); costs one more pass.
  bool check_map = false;

  [[nodiscard]] static slam::SlamConfig threaded_slam() {
    slam::SlamConfig c;
    c.threaded = true;
    return c;
  }
};

// The files a run writes into its folder (what --force replaces, and nothing else).
[[nodiscard]] std::vector<std::filesystem::path> run_outputs();

struct RunResult {
  nlohmann::json summary;  // run.json
  Trajectory trajectory;   // world frame
  std::size_t frames = 0, tracked = 0, dropped = 0;
};

// Runs the pipeline and writes every output into config.out; throws InputError (naming the
// file or value) on bad input, before anything is written where it can be.
RunResult run_recording(const RunConfig& config);
// The same on frames that are not a TUM folder (a rosbag): config.dataset only names the run
// (run.json, the report); config.stereo must be false. The recording's ground truth, if any, is
// scored against.
RunResult run_recording(const RunConfig& config, const io::RgbdRecording& recording);

// The level-camera start pose (see RunConfig::world_from_start).
[[nodiscard]] Rigid3d level_camera_start();

}  // namespace minemap::pipeline
