// A quick simulated-roadway SLAM check for the default `make test`: 300 frames (10 s at 30 Hz,
// 15 m) of a roadway seed the tuning never used, through the default (single-threaded) mode,
// every frame tracked and the APE within its bound. The longer runs are in slam_sim_tests.

#include <gtest/gtest.h>
#include <unistd.h>

#include <iostream>

#include "minemap/eval/trajectory_metrics.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/sim/recording.hpp"
#include "minemap/slam/system.hpp"

namespace minemap::slam {
namespace {

namespace fs = std::filesystem;

constexpr std::size_t kFrames = 300;

double path_length(const Trajectory& trajectory) {
  double length = 0.0;
  for (std::size_t i = 1; i < trajectory.size(); ++i) {
    length += (trajectory[i].world_from_camera.translation() -
               trajectory[i - 1].world_from_camera.translation())
                  .norm();
  }
  return length;
}

TEST(QuickSimulatedRoadway, DefaultModeTracksEveryFrameWithinTheApeBound) {
  const fs::path dir = fs::temp_directory_path() / "minemap-tests" /
                       ("QuickSimulatedRoadway-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  sim::RecordingConfig recording;
  recording.roadway.seed = 11;
  recording.roadway.length_m = 25.0;
  recording.motion.max_frames = static_cast<int>(kFrames);
  (void)sim::write_recording(dir, recording);
  const io::TumDataset data = io::TumDataset::open(dir);
  ASSERT_EQ(data.size(), kFrames);

  SlamSystem system(io::read_rig_config(dir / "camera.yaml").color_camera());
  for (std::size_t i = 0; i < data.size(); ++i) {
    const FrameReport r = system.process(data.load(i));
    EXPECT_TRUE(r.state == TrackingState::kTracked || r.state == TrackingState::kRelocalized)
        << "frame " << i << " " << to_string(r.state);
  }
  const Trajectory trajectory = system.trajectory();
  ASSERT_EQ(trajectory.size(), kFrames);
  const double length = path_length(*data.groundtruth());
  ASSERT_GT(length, 10.0);
  eval::ApeConfig ape;
  ape.alignment = eval::Alignment::kSe3;
  const double rmse = eval::compute_ape(*data.groundtruth(), trajectory, ape).statistics.rmse;
  RecordProperty("ape_rmse_m", std::to_string(rmse));
  std::cout << "APE " << rmse << " m RMSE on " << length << " m of path\n";
  // The default mode gives 0.15 % of the path on the clear 100 m roadway (docs/slam.md);
  // 0.5 % leaves room for a different seed and a shorter run.
  EXPECT_LT(rmse, 0.005 * length) << "APE " << rmse << " m on " << length << " m";
  EXPECT_TRUE(system.map().invariant_violations().empty());
  fs::remove_all(dir);
}

// Keypoints on the ribs' occluding edges that took the wall's depth behind them made every
// step about 1 % too long (Sim(3) scale 0.989 on this recording; docs/slam.md, "Depth at
// occluding edges"). Ideal depth, so that only the SLAM is measured.
TEST(QuickSimulatedRoadway, StraightRoadwayTrajectoryHasTheTrueScale) {
  const fs::path dir = fs::temp_directory_path() / "minemap-tests" /
                       ("QuickSimulatedRoadwayScale-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  sim::RecordingConfig recording;
  recording.roadway.length_m = 30.0;
  recording.roadway.junction_spacing_m = 0.0;
  recording.roadway.furniture = false;
  recording.motion.rate_hz = 20.0;
  recording.motion.max_frames = static_cast<int>(kFrames);
  recording.render.depth.noise = false;
  (void)sim::write_recording(dir, recording);
  const io::TumDataset data = io::TumDataset::open(dir);
  ASSERT_EQ(data.size(), kFrames);

  SlamConfig config;
  config.loop_closing.enabled = false;  // a straight roadway has no loop
  config.rgbd.edge_depth_jump = 0.05;   // the depth-edge rule, off by default (frame.hpp)
  SlamSystem system(io::read_rig_config(dir / "camera.yaml").color_camera(), config);
  for (std::size_t i = 0; i < data.size(); ++i) (void)system.process(data.load(i));
  eval::ApeConfig ape;
  ape.alignment = eval::Alignment::kSim3;
  const double scale =
      eval::compute_ape(*data.groundtruth(), system.trajectory(), ape).alignment.scale;
  RecordProperty("sim3_scale", std::to_string(scale));
  EXPECT_NEAR(scale, 1.0, 0.002);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace minemap::slam
