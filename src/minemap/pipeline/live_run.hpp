#pragma once
// The pipeline of `minemap run` on a live camera: frames are pushed as they arrive, into a
// bounded queue whose oldest frame goes when the run falls behind (as a camera driver's queue,
// and FrameSource with --realtime); the run's own thread filters the depth and drives a
// RunSession; what a robot needs (poses, tracking state, occupied voxels, the vehicle's
// feasible floor) goes out through callbacks on that thread. The header includes no C++20
// header: the ROS 1 node (C++17, its message headers do not compile as C++20) uses it.

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "minemap/geometry/rigid3.hpp"
#include "minemap/io/rgbd_recording.hpp"

namespace minemap::pipeline {

struct RunConfig;  // run.hpp

struct LivePose {
  std::size_t frame = 0;  // in push order
  double timestamp_s = 0.0;
  Rigid3d world_from_camera;  // the map's world frame (z up)
  double latency_ms = 0.0;    // from push() to the pose being known
};

struct LiveStatus {
  std::size_t frame = 0;
  double timestamp_s = 0.0;
  std::string state;  // slam::to_string: "ok", "lost", ...
  std::size_t keyframes = 0, pushed = 0, processed = 0, with_pose = 0, dropped = 0;
  double slam_ms = 0.0;  // this frame's SLAM time
};

struct OccupiedVoxels {
  double resolution_m = 0.05;
  std::vector<Eigen::Vector3f> centres_world;  // voxel and pruned-leaf centres
};

// The vehicle's feasible floor: x fastest from (origin_x_m, origin_y_m), the corner of cell
// (0, 0); 0 where the vehicle fits at some heading, 100 where the floor is known and it does
// not, -1 unknown (ROS OccupancyGrid's values).
struct FeasibleFloor {
  std::string vehicle;
  double resolution_m = 0.05;
  double origin_x_m = 0.0, origin_y_m = 0.0, floor_z_m = 0.0;
  int width = 0, height = 0;
  std::vector<std::int8_t> cells;
  double seconds = 0.0;  // to compute
};

// A path for the configured vehicle over the map as it stands (feasible/planner.hpp's hybrid
// A*, as `minemap feasible plan`), in the map's world frame.
struct LivePathPose {
  double x = 0.0, y = 0.0, z = 0.0, heading_rad = 0.0, clearance_m = 0.0;
  bool reverse = false;
};
struct LivePlan {
  std::string status;  // "found", "start infeasible", "goal infeasible", "no path"
  std::string reason;  // why there is none, naming the pose and the cell's state
  std::vector<LivePathPose> poses;
  double length_m = 0.0, min_clearance_m = 0.0, seconds = 0.0;
};

struct LiveCallbacks {
  std::function<void(const LivePose&)> pose;
  std::function<void(const LiveStatus&)> status;
  // Every frame's pose so far as it stands now (bundle adjustment and loop closures move them),
  // with the occupied voxels.
  std::function<void(const Trajectory&)> trajectory;
  std::function<void(const OccupiedVoxels&)> occupied;
  std::function<void(const FeasibleFloor&)> floor;  // only with a vehicle
};

struct LiveRunConfig {
  std::size_t capacity = 3;     // frames waiting at most (FrameSource's)
  double map_period_s = 1.0;    // occupied voxels and the trajectory at most this often
  double floor_period_s = 5.0;  // the feasible floor at most this often (it costs ~0.1-1 s)
};

class LiveRun {
 public:
  // config: the same RunConfig `minemap run` takes (config.dataset and config.out unused).
  LiveRun(const RunConfig& config, LiveRunConfig live, LiveCallbacks callbacks);
  ~LiveRun();  // finish() if not done
  LiveRun(const LiveRun&) = delete;
  LiveRun& operator=(const LiveRun&) = delete;

  // From any thread; never blocks on the run.
  void push(io::RgbdFrame frame);
  // Writes map.mmap, map.bt (OctoMap) and trajectory.txt into folder (atomically), between two
  // frames on the run's thread; returns the files written. Rethrows what writing threw.
  std::vector<std::filesystem::path> save(const std::filesystem::path& folder);
  // Plans from one floor pose (x, y, heading; world frame) to another over the map as it stands,
  // between two frames on the run's thread. InputError without a vehicle in the config or before
  // the first frame; "no path" and its reason are a result, not an error.
  LivePlan plan(double from_x, double from_y, double from_heading_rad, double to_x, double to_y,
                double to_heading_rad);
  // Processes the frames still waiting, finishes the run (threaded SLAM's last keyframes, the
  // map re-placed with the final poses) and publishes the final map and floor. Idempotent.
  void finish();
  // Rethrows what stopped the run's thread, if anything did.
  void check() const;

  struct State;

 private:
  std::unique_ptr<State> state_;
};

}  // namespace minemap::pipeline
