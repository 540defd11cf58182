// Loop closing end to end on simulated roadways with exact ground truth (minemap sim): the loop
// layout driven a little more than once round closes where the route truly returns, with the
// loop transform the ground truth gives, and lowers the error; a straight roadway whose steel
// sets repeat every metre closes no loop at all (perceptual aliasing must not pass).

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

struct SlamRun {
  Trajectory trajectory;
  std::vector<LoopClosure> closures;
  std::size_t lost = 0;
};

fs::path record(const std::string& name, const sim::RecordingConfig& config) {
  // ctest runs every test in its own process, possibly at once: one folder per process.
  const fs::path dir =
      fs::temp_directory_path() / "minemap-tests" / (name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  (void)sim::write_recording(dir, config);
  return dir;
}

SlamRun run_slam(const fs::path& dir, bool loop_closing) {
  const io::TumDataset data = io::TumDataset::open(dir);
  SlamConfig config;
  config.loop_closing.enabled = loop_closing;
  SlamSystem system(io::read_rig_config(dir / "camera.yaml").color_camera(), config);
  SlamRun run;
  for (std::size_t i = 0; i < data.size(); ++i) {
    const FrameReport r = system.process(data.load(i));
    run.lost += r.state == TrackingState::kLost ? 1 : 0;
  }
  EXPECT_TRUE(system.map().invariant_violations().empty());
  run.trajectory = system.trajectory();
  run.closures = system.loop_closures();
  return run;
}

double ape_rmse(const Trajectory& reference, const Trajectory& estimate) {
  eval::ApeConfig config;
  config.alignment = eval::Alignment::kSe3;
  return eval::compute_ape(reference, estimate, config).statistics.rmse;
}

TEST(LoopClosing, ClosesTheSimulatedLoopWhereTheRouteReturns) {
  sim::RecordingConfig config;
  config.roadway.layout = sim::LayoutKind::kLoop;
  config.roadway.seed = 3;
  config.roadway.length_m = 14.0;
  config.roadway.loop_spacing_m = 12.0;
  config.motion.rate_hz = 20.0;
  config.motion.laps = 1.35;
  const fs::path dir = record("LoopClosing", config);
  const Trajectory truth = *io::TumDataset::open(dir).groundtruth();
  const SlamRun with = run_slam(dir, true);
  const SlamRun without = run_slam(dir, false);
  EXPECT_EQ(with.lost, 0u);
  ASSERT_EQ(without.closures.size(), 0u);
  // The route comes back to its start once: one loop, and no closure anywhere else.
  ASSERT_EQ(with.closures.size(), 1u);
  for (const LoopClosure& c : with.closures) {
    const Rigid3d world_from_current = truth[c.frame_index].world_from_camera;
    const Rigid3d world_from_loop = truth[c.loop_frame_index].world_from_camera;
    EXPECT_LT((world_from_current.translation() - world_from_loop.translation()).norm(), 4.0)
        << "frames " << c.frame_index << " and " << c.loop_frame_index << " are not one place";
    const Rigid3d error =
        (world_from_current.inverse() * world_from_loop).inverse() * c.current_from_loop;
    EXPECT_LT(error.translation().norm(), 0.1);
    EXPECT_LT(rotation_angle_rad(error), 1.0 * M_PI / 180.0);
    EXPECT_GE(c.verification.inliers, 50);
  }
  const double rmse_with = ape_rmse(truth, with.trajectory);
  const double rmse_without = ape_rmse(truth, without.trajectory);
  std::cout << "APE " << rmse_with << " m with loop closing, " << rmse_without << " m without\n";
  RecordProperty("ape_with_m", std::to_string(rmse_with));
  RecordProperty("ape_without_m", std::to_string(rmse_without));
  EXPECT_LT(rmse_with, rmse_without);
  fs::remove_all(dir);
}

TEST(LoopClosing, NoLoopOnAStraightRoadwayOfRepeatingSteelSets) {
  sim::RecordingConfig config;
  config.roadway.seed = 5;
  config.roadway.length_m = 60.0;
  config.roadway.curve_fraction = 0.0;
  config.roadway.junction_spacing_m = 0.0;
  config.roadway.rib_spacing_m = 1.0;
  config.motion.rate_hz = 20.0;
  config.motion.max_frames = 680;  // 51 m: short of the blank wall at the dead end
  const fs::path dir = record("LoopClosingStraight", config);
  const SlamRun run = run_slam(dir, true);
  EXPECT_LT(run.lost, run.trajectory.size() / 50) << "the run is to go the whole way";
  EXPECT_EQ(run.closures.size(), 0u) << "a false loop on a roadway that never returns";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace minemap::slam
