// The real-mine mode on the Jinchuan scan: the camera path stays inside the
// drift and rendered depth lies on the scanned surface.

#include "minemap/sim/scan.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <opencv2/core.hpp>

#include "minemap/core/error.hpp"
#include "minemap/io/pcd.hpp"
#include "support/test_data.hpp"

namespace minemap::sim {
namespace {

constexpr const char* kScan = "jinchuan_mine_lidar_pcd/dataset/2025-04-21-11-04-46.pcd";

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

TEST(ScanMode, PathStaysInsideTheDrift) {
  MINEMAP_REQUIRE_DATA(data, kScan);
  const ScanConfig config;
  const ScanScene scene = load_scan(data, config);
  const std::vector<Eigen::Vector3d> path = drift_centre_line(scene, config);
  RigMotionConfig motion;
  motion.speed_mps = 10.0;  // every 0.33 m of the whole path
  const Trajectory trajectory = path_trajectory(path, motion);
  ASSERT_GT(trajectory.size(), 10u);
  const double length = (path.back() - path.front()).norm();
  EXPECT_GT(length, 20.0);
  EXPECT_GT(min_clearance_m(scene, trajectory), 0.5);
  std::printf("centre line %.1f m (end to end), clearance %.2f m\n", length,
              min_clearance_m(scene, trajectory));
}

TEST(ScanMode, RenderedDepthLiesOnTheScan) {
  MINEMAP_REQUIRE_DATA(data, kScan);
  const ScanConfig config;
  const ScanScene scene = load_scan(data, config);
  RigMotionConfig motion;
  motion.speed_mps = 5.0;
  motion.max_frames = 60;
  const Trajectory trajectory = path_trajectory(drift_centre_line(scene, config), motion);
  RenderConfig render;
  render.depth.noise = false;
  const PinholeCamera camera = oak_rgb_camera();
  const NoiseTable texture(1);
  std::vector<double> to_points, to_surface;
  std::size_t returns = 0, pixels = 0;
  for (std::size_t i : {0u, 30u, 59u}) {
    const Rigid3d& pose = trajectory[i].world_from_camera;
    const RenderedFrame frame = render_scan_frame(scene, camera, render, texture, pose, i);
    for (int y = 0; y < camera.height; y += 4) {
      for (int x = 0; x < camera.width; x += 4) {
        ++pixels;
        const float z = frame.depth_m.at<float>(y, x);
        if (z <= 0.0f) continue;
        ++returns;
        const Eigen::Vector3d p_camera(z * (x - camera.cx) / camera.fx,
                                       z * (y - camera.cy) / camera.fy, z);
        const Eigen::Vector3f p = (pose * p_camera).cast<float>();
        const auto nearest = scene.index.nearest(p, 1)[0];
        to_points.push_back(nearest.distance_m);
        to_surface.push_back(
            std::abs(scene.normals[nearest.index].dot(p - scene.points[nearest.index])));
      }
    }
  }
  // Off the surface (along the nearest point's normal) the error is small; to the
  // nearest point it includes the scan's spacing (discs span the gaps).
  const double median = quantile(to_surface, 0.5), p95 = quantile(to_surface, 0.95);
  const double fraction = static_cast<double>(returns) / static_cast<double>(pixels);
  std::printf(
      "off-surface median %.3f m, p95 %.3f m; to nearest point median %.3f m, p95 %.3f m; "
      "returns %.1f %%\n",
      median, p95, quantile(to_points, 0.5), quantile(to_points, 0.95), 100.0 * fraction);
  EXPECT_LT(median, 0.05);
  EXPECT_LT(p95, 0.15);
  EXPECT_LT(quantile(to_points, 0.5), 0.15);
  EXPECT_GT(fraction, 0.8);  // holes: the drift beyond the 9 m range, gaps in the scan
}

// Dust as on the roadway: false near returns (a particle near the lens), more
// dropouts farther away, and haze that lifts the dark parts and lowers contrast.
TEST(ScanMode, DustAddsNearReturnsDropoutsAndHaze) {
  MINEMAP_REQUIRE_DATA(data, kScan);
  const ScanConfig config;
  const ScanScene scene = load_scan(data, config);
  RigMotionConfig motion;
  motion.max_frames = 20;
  const Trajectory trajectory = path_trajectory(drift_centre_line(scene, config), motion);
  const PinholeCamera camera = oak_rgb_camera();
  const NoiseTable texture(1);
  const Rigid3d& pose = trajectory[10].world_from_camera;
  RenderConfig clear_config, dusty_config;
  dusty_config.dust_density = 1.0;
  const RenderedFrame clear = render_scan_frame(scene, camera, clear_config, texture, pose, 10);
  const RenderedFrame dusty = render_scan_frame(scene, camera, dusty_config, texture, pose, 10);
  int near_clear = 0, near_dusty = 0;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const float ideal = clear.ideal_depth_m.at<float>(y, x);
      auto is_near = [&](const RenderedFrame& f) {
        const float z = f.depth_m.at<float>(y, x);
        return z > 0.0f && z < 2.0f && (ideal == 0.0f || z < 0.6f * ideal);
      };
      near_clear += is_near(clear);
      near_dusty += is_near(dusty);
    }
  }
  // 4 % of the pixels at density 1 carry a particle; most of them are nearer than the wall.
  EXPECT_EQ(near_clear, 0);
  EXPECT_GT(near_dusty, 0.02 * camera.width * camera.height);
  EXPECT_LT(near_dusty, 0.05 * camera.width * camera.height);
  EXPECT_LT(cv::countNonZero(dusty.depth_m), cv::countNonZero(clear.depth_m));
  // The ideal depth is the scene's, whatever the air.
  EXPECT_EQ(cv::norm(clear.ideal_depth_m, dusty.ideal_depth_m, cv::NORM_INF), 0.0);
  cv::Mat grey_clear, grey_dusty;
  cv::extractChannel(clear.rgb, grey_clear, 2);
  cv::extractChannel(dusty.rgb, grey_dusty, 2);
  cv::Scalar mean_clear, sd_clear, mean_dusty, sd_dusty;
  cv::meanStdDev(grey_clear, mean_clear, sd_clear);
  cv::meanStdDev(grey_dusty, mean_dusty, sd_dusty);
  EXPECT_GT(mean_dusty[0], mean_clear[0]);  // the airlight fills the dark far end
  EXPECT_LT(sd_dusty[0], 0.9 * sd_clear[0]);
}

TEST(ScanMode, MissingFileAndTooSmallCloudAreInputErrors) {
  const auto dir = test::scratch_dir();
  EXPECT_THROW((void)load_scan(dir / "missing.pcd", {}), InputError);
  PointCloud tiny;
  for (int i = 0; i < 50; ++i) tiny.points.emplace_back(0.1f * i, 0.0f, 0.0f);
  io::write_pcd(dir / "tiny.pcd", tiny);
  try {
    (void)load_scan(dir / "tiny.pcd", {});
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tiny.pcd"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace minemap::sim
