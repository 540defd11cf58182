// Sensor timing of the simulated camera: a rolling-shutter colour image (one pose per row)
// and a depth image taken after the colour image; with both at 0, today's render.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "minemap/core/error.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/sim/recording.hpp"
#include "minemap/sim/render.hpp"
#include "minemap/sim/rig.hpp"
#include "minemap/sim/roadway.hpp"
#include "support/test_data.hpp"

namespace minemap::sim {
namespace {

namespace fs = std::filesystem;

Roadway roadway(std::uint64_t seed) {
  RoadwayConfig config;
  config.length_m = 30.0;
  config.seed = seed;
  config.junction_spacing_m = 20.0;
  return generate_roadway(config);
}

double max_difference(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }

// The continuous motion is the one the trajectory samples, so a moving render of a
// synchronized global-shutter camera is today's render, byte for byte.
TEST(SimShutter, ZeroReadoutAndDelayIsTodaysRender) {
  const Roadway r = roadway(31);
  RigMotionConfig motion;
  motion.seed = 31;
  motion.mount = RigMount::kHandheld;
  const Trajectory trajectory = rig_trajectory(r.route_xy, false, motion);
  const RigMotion pose_at = rig_motion(r.route_xy, false, motion);
  for (const std::size_t i : {std::size_t{0}, std::size_t{7}, trajectory.size() - 1}) {
    const Rigid3d p = pose_at(trajectory[i].timestamp_s);
    EXPECT_EQ(p.translation(), trajectory[i].world_from_camera.translation()) << i;
    EXPECT_EQ(p.rotation().coeffs(), trajectory[i].world_from_camera.rotation().coeffs()) << i;
  }
  RenderConfig config;
  config.dust_density = 0.3;
  config.motion_blur_samples = 2;
  const Renderer renderer(oak_rgb_camera(), config);
  const std::size_t i = 40;
  const double t = trajectory[i].timestamp_s, dt = t - trajectory[i - 1].timestamp_s;
  const RenderedFrame today = renderer.render(r.world, trajectory[i].world_from_camera, i,
                                              &trajectory[i - 1].world_from_camera);
  const RenderedFrame moving = renderer.render(
      r.world, [&](double d) { return pose_at(t + d); }, i, dt);
  EXPECT_EQ(max_difference(today.rgb, moving.rgb), 0.0);
  EXPECT_EQ(max_difference(today.depth_m, moving.depth_m), 0.0);
  EXPECT_EQ(max_difference(today.ideal_depth_m, moving.ideal_depth_m), 0.0);
}

// A camera turning about its own centre (120 degrees/s, 4 degrees per 30 Hz frame, about
// fr1_rpy's fastest) through a rolling shutter of 33 ms: each row is the same row of a
// global-shutter render at that row's time. The row is traced with exactly that pose; the
// only difference is that the obstacle culling sees a one-row cone instead of a 16-row tile
// (conservative either way), so equality is exact up to ties between equally near surfaces:
// at most 0.2 % of a row's values may differ, by one grey level. Against the render at the
// frame's own time the top and bottom rows are sheared by ~30 px and differ widely.
TEST(SimShutter, RollingShutterRowIsTheGlobalRenderAtTheRowsTime) {
  const Roadway r = roadway(32);
  const Rigid3d start = rig_trajectory(r.route_xy, false, RigMotionConfig{})[60].world_from_camera;
  const double rate_rad_s = 120.0 * M_PI / 180.0;
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, 1.0, 0.2).normalized();  // mostly yaw
  auto pose_at = [&](double dt) {
    return Rigid3d(start.rotation() * Eigen::Quaterniond(Eigen::AngleAxisd(rate_rad_s * dt, axis)),
                   start.translation());
  };
  RenderConfig config;
  config.color_readout_s = 0.033;
  const Renderer rolling(oak_rgb_camera(), config);
  const Renderer global(oak_rgb_camera(), RenderConfig{});
  const RenderedFrame frame = rolling.render(r.world, pose_at, 60, 0.0);
  const RenderedFrame at_stamp = global.render(r.world, pose_at(0.0), 60);
  const int rows = frame.rgb.rows;
  for (const int v : {0, 5, 100, 240, 383, rows - 1}) {
    const double row_s = (v - 0.5 * rows) / rows * config.color_readout_s;
    const RenderedFrame at_row = global.render(r.world, pose_at(row_s), 60);
    cv::Mat diff;
    cv::absdiff(frame.rgb.row(v), at_row.rgb.row(v), diff);
    EXPECT_LE(max_difference(frame.rgb.row(v), at_row.rgb.row(v)), 1.0) << "row " << v;
    EXPECT_LE(cv::countNonZero(diff.reshape(1)), 3 * frame.rgb.cols * 2 / 1000) << "row " << v;
    const double shear_px = std::abs(row_s) * rate_rad_s * oak_rgb_camera().fx;
    if (shear_px > 10.0) {
      EXPECT_GT(cv::norm(frame.rgb.row(v), at_stamp.rgb.row(v), cv::NORM_L1) / frame.rgb.cols, 10.0)
          << "row " << v << " sheared " << shear_px << " px";
    }
  }
  // Depth is a global-shutter image of the frame's time, as without the rolling shutter.
  EXPECT_EQ(max_difference(frame.depth_m, at_stamp.depth_m), 0.0);
}

// Depth taken 12 ms after colour is the depth of the pose 12 ms later; colour is not moved.
TEST(SimShutter, DelayedDepthIsRenderedAtTheLaterPose) {
  const Roadway r = roadway(33);
  RigMotionConfig motion;
  motion.seed = 33;
  motion.mount = RigMount::kHandheld;
  const RigMotion pose_at = rig_motion(r.route_xy, false, motion);
  RenderConfig config;
  config.depth_delay_s = 0.012;
  const double t = 3.0;
  const RenderedFrame frame = Renderer(oak_rgb_camera(), config)
                                  .render(
                                      r.world, [&](double d) { return pose_at(t + d); }, 90, 0.0);
  const Renderer global(oak_rgb_camera(), RenderConfig{});
  const RenderedFrame colour = global.render(r.world, pose_at(t), 90);
  const RenderedFrame depth = global.render(r.world, pose_at(t + 0.012), 90);
  EXPECT_EQ(max_difference(frame.rgb, colour.rgb), 0.0);
  EXPECT_EQ(max_difference(frame.depth_m, depth.depth_m), 0.0);
  EXPECT_EQ(max_difference(frame.ideal_depth_m, depth.ideal_depth_m), 0.0);
  EXPECT_GT(max_difference(frame.ideal_depth_m, colour.ideal_depth_m), 0.0);
}

// The recording says what it did: camera.yaml's readout and depth_synchronized: 0, depth.txt
// stamped the delay after rgb.txt, and each colour frame still associated with its own depth.
TEST(SimShutter, RecordingWritesItsTimingTruthfully) {
  const fs::path dir = test::scratch_dir();
  RecordingConfig config;
  config.roadway.seed = 34;
  config.roadway.length_m = 15.0;
  config.render.seed = 34;
  config.render.color_readout_s = 0.024;
  config.render.depth_delay_s = 0.015;
  config.motion.max_frames = 4;
  (void)write_recording(dir, config);
  const io::RigConfig rig = io::read_rig_config(dir / "camera.yaml");
  EXPECT_DOUBLE_EQ(rig.color_readout_s, 0.024);
  EXPECT_FALSE(rig.depth_synchronized);
  const io::TumDataset dataset = io::TumDataset::open(dir);
  ASSERT_EQ(dataset.size(), 4u);
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    const io::RgbdFrame frame = dataset.load(i);
    EXPECT_NEAR(frame.depth_timestamp_s - frame.timestamp_s, 0.015, 1e-6) << i;
    EXPECT_NEAR(frame.timestamp_s, static_cast<double>(i) / 30.0, 1e-6) << i;
  }
  std::ifstream meta(dir / "metadata.json");
  const std::string text{std::istreambuf_iterator<char>(meta), std::istreambuf_iterator<char>()};
  EXPECT_NE(text.find("\"color_readout_s\": 0.024"), std::string::npos);
  EXPECT_NE(text.find("\"depth_delay_s\": 0.015"), std::string::npos);

  const fs::path plain = test::scratch_dir() / "plain";
  config.render.color_readout_s = config.render.depth_delay_s = 0.0;
  (void)write_recording(plain, config);
  const io::RigConfig plain_rig = io::read_rig_config(plain / "camera.yaml");
  EXPECT_EQ(plain_rig.color_readout_s, 0.0);
  EXPECT_TRUE(plain_rig.depth_synchronized);
}

TEST(SimShutter, BadTimingIsRejectedByName) {
  RenderConfig config;
  config.color_readout_s = -0.01;
  try {
    config.validate();
    FAIL() << "negative readout accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("readout -0.01"), std::string::npos) << e.what();
  }
  config.color_readout_s = 0.0;
  config.depth_delay_s = 1.5;
  EXPECT_THROW(config.validate(), InputError);
}

// The largest turn between consecutive frames, degrees.
double max_turn_deg(const Trajectory& t) {
  double max_rad = 0.0;
  for (std::size_t i = 1; i < t.size(); ++i) {
    const Eigen::Quaterniond relative =
        t[i - 1].world_from_camera.rotation().conjugate() * t[i].world_from_camera.rotation();
    max_rad = std::max(max_rad, Eigen::AngleAxisd(relative.normalized()).angle());
  }
  return max_rad * 180.0 / M_PI;
}

// The shaking hand: turns per frame grow with the factor (fr1_rpy-like at 5), the path stays,
// and 1 is the ordinary motion exactly.
TEST(SimShutter, ShakeScalesTheTurnsBetweenFrames) {
  const Roadway r = roadway(21);
  RigMotionConfig motion;
  motion.mount = RigMount::kHandheld;
  motion.max_frames = 400;
  const Trajectory plain = rig_trajectory(r.route_xy, false, motion);
  motion.shake = 1.0;
  const Trajectory one = rig_trajectory(r.route_xy, false, motion);
  ASSERT_EQ(plain.size(), one.size());
  for (std::size_t i = 0; i < plain.size(); ++i) {
    ASSERT_EQ(plain[i].world_from_camera.translation(), one[i].world_from_camera.translation());
  }
  motion.shake = 5.0;
  const Trajectory shaken = rig_trajectory(r.route_xy, false, motion);
  ASSERT_EQ(shaken.size(), plain.size());
  const double plain_deg = max_turn_deg(plain), shaken_deg = max_turn_deg(shaken);
  EXPECT_LT(plain_deg, 1.5);
  EXPECT_GT(shaken_deg, 3.0) << "plain " << plain_deg;
  EXPECT_GT(shaken_deg, 3.0 * plain_deg);
  EXPECT_LT(shaken_deg, 8.0);
  // Position on the route does not depend on the shake (sway and bounce keep their rate).
  EXPECT_LT(
      (shaken.back().world_from_camera.translation() - plain.back().world_from_camera.translation())
          .norm(),
      1e-9);
  motion.shake = 0.5;
  EXPECT_THROW(motion.validate(), InputError);
}

}  // namespace
}  // namespace minemap::sim
