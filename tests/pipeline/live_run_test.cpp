// pipeline::LiveRun, the run of a pushed camera stream (what minemap_ros drives), without ROS:
// frames of TUM fr1_rpy pushed one by one give, single-threaded, exactly the trajectory
// run_recording gives on the same frames; poses, the trajectory, occupied voxels and the
// feasible floor come through the callbacks; save() writes the maps between frames.

#include "minemap/pipeline/live_run.hpp"

#include <gtest/gtest.h>

#include <mutex>

#include "minemap/core/error.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/pipeline/run.hpp"
#include "support/test_data.hpp"

namespace minemap::pipeline {
namespace {

namespace fs = std::filesystem;

constexpr std::size_t kFrames = 60;

RunConfig single_threaded(const fs::path& data, const fs::path& out) {
  RunConfig c;
  c.dataset = data;
  c.rig = *io::named_rig("tum-fr1");
  c.out = out;
  c.max_frames = kFrames;
  c.slam.threaded = false;
  c.world_from_start = level_camera_start();  // live has no ground truth: the same world
  c.vehicle = io::read_vehicle_config("config/vehicles/inspection-robot.yaml");
  c.write_report = false;
  return c;
}

struct Received {
  std::mutex mutex;
  std::vector<LivePose> poses;
  Trajectory trajectory;
  std::size_t statuses = 0, voxel_sets = 0, floors = 0, voxels = 0;
};

LiveCallbacks callbacks(Received& r) {
  LiveCallbacks c;
  c.pose = [&r](const LivePose& p) {
    std::lock_guard lock(r.mutex);
    r.poses.push_back(p);
  };
  c.status = [&r](const LiveStatus&) {
    std::lock_guard lock(r.mutex);
    ++r.statuses;
  };
  c.trajectory = [&r](const Trajectory& t) {
    std::lock_guard lock(r.mutex);
    r.trajectory = t;
  };
  c.occupied = [&r](const OccupiedVoxels& v) {
    std::lock_guard lock(r.mutex);
    ++r.voxel_sets;
    r.voxels = v.centres_world.size();
  };
  c.floor = [&r](const FeasibleFloor& f) {
    std::lock_guard lock(r.mutex);
    ++r.floors;
    EXPECT_EQ(f.cells.size(), static_cast<std::size_t>(f.width) * f.height);
  };
  return c;
}

TEST(LiveRun, PushedFramesGiveTheRunsTrajectory) {
  MINEMAP_REQUIRE_DATA(data, "tum_rgbd_freiburg1_rpy");
  const fs::path dir = test::scratch_dir();
  const RunConfig config = single_threaded(data, dir / "offline");
  const io::TumDataset dataset = io::TumDataset::open(data, {0.02, config.rig.depth_scale});
  const RunResult offline = run_recording(config, dataset);

  Received received;
  LiveRunConfig live;
  live.capacity = kFrames;  // nothing dropped: the same frames as offline
  live.map_period_s = 0.0;
  live.floor_period_s = 0.0;
  {
    LiveRun run(config, live, callbacks(received));
    for (std::size_t i = 0; i < kFrames; ++i) run.push(dataset.load(i));
    const std::vector<fs::path> files = run.save(dir / "maps");
    EXPECT_EQ(files.size(), 3u);
    for (const fs::path& f : files) EXPECT_TRUE(fs::exists(f)) << f;
    run.finish();
    run.finish();  // idempotent
  }
  std::lock_guard lock(received.mutex);
  EXPECT_EQ(received.statuses, kFrames);
  EXPECT_GT(received.voxel_sets, 0u);
  EXPECT_GT(received.voxels, 0u);
  EXPECT_GT(received.floors, 0u);
  ASSERT_EQ(received.poses.size(), offline.trajectory.size());
  ASSERT_EQ(received.trajectory.size(), offline.trajectory.size());
  for (std::size_t i = 0; i < offline.trajectory.size(); ++i) {
    EXPECT_EQ(received.trajectory[i].timestamp_s, offline.trajectory[i].timestamp_s);
    EXPECT_LT((received.trajectory[i].world_from_camera.translation() -
               offline.trajectory[i].world_from_camera.translation())
                  .norm(),
              1e-9)
        << i;
    EXPECT_GE(received.poses[i].latency_ms, 0.0);
  }
}

TEST(LiveRun, DropsTheOldestWhenBehindAndRefusesABadVehicle) {
  MINEMAP_REQUIRE_DATA(data, "tum_rgbd_freiburg1_rpy");
  const fs::path dir = test::scratch_dir();
  RunConfig config = single_threaded(data, dir);
  const io::TumDataset dataset = io::TumDataset::open(data, {0.02, config.rig.depth_scale});
  Received received;
  LiveRunConfig live;
  live.capacity = 1;
  std::vector<io::RgbdFrame> frames;
  for (std::size_t i = 0; i < 20; ++i) frames.push_back(dataset.load(i));
  {
    LiveRun run(config, live, callbacks(received));
    for (io::RgbdFrame& f : frames) run.push(std::move(f));  // far faster than it runs
    run.finish();
  }
  EXPECT_LT(received.statuses, 20u);
  EXPECT_GT(received.statuses, 0u);
  config.vehicle->width_m = -1.0;
  EXPECT_THROW(LiveRun(config, live, callbacks(received)), InputError);
}

}  // namespace
}  // namespace minemap::pipeline
