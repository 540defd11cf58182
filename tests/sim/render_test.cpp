// The renderer and sensor model: ideal depth on the surface, noise as modelled,
// determinism from the seed.

#include "minemap/sim/render.hpp"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>

#include "minemap/core/error.hpp"
#include "minemap/sim/random.hpp"
#include "minemap/sim/rig.hpp"
#include "minemap/sim/roadway.hpp"

namespace minemap::sim {
namespace {

Eigen::Vector3d backproject(const PinholeCamera& camera, const Rigid3d& world_from_camera, int u,
                            int v, double z) {
  return world_from_camera *
         Eigen::Vector3d((u - camera.cx) / camera.fx * z, (v - camera.cy) / camera.fy * z, z);
}

struct Scene {
  Roadway roadway;
  Trajectory trajectory;
};

Scene scene(double length, std::uint64_t seed) {
  RoadwayConfig config;
  config.length_m = length;
  config.seed = seed;
  config.junction_spacing_m = 20.0;
  Scene s{generate_roadway(config), {}};
  RigMotionConfig motion;
  motion.seed = seed;
  s.trajectory = rig_trajectory(s.roadway.route_xy, false, motion);
  return s;
}

TEST(SimRender, IdealDepthBackProjectsOntoTheSurface) {
  const Scene s = scene(40.0, 11);
  const Renderer renderer(oak_rgb_camera(), RenderConfig{});
  const PinholeCamera& camera = renderer.camera();
  for (std::size_t i = 0; i < s.trajectory.size(); i += 300) {
    const Rigid3d& pose = s.trajectory[i].world_from_camera;
    const RenderedFrame frame = renderer.render(s.roadway.world, pose, i);
    int valid = 0;
    for (int v = 0; v < camera.height; v += 3) {
      for (int u = 0; u < camera.width; u += 3) {
        const float z = frame.ideal_depth_m.at<float>(v, u);
        ASSERT_GT(z, 0.0f);
        const Eigen::Vector3d p = backproject(camera, pose, u, v, z);
        // float depth: about 1e-7 relative
        ASSERT_NEAR(s.roadway.world.distance(p), 0.0, 2e-6 * z + 1e-6) << u << "," << v;
        ++valid;
      }
    }
    EXPECT_GT(valid, 30000);
  }
}

TEST(SimRender, SensorDepthStaysWithinTheNoiseModel) {
  const Scene s = scene(40.0, 12);
  const Renderer renderer(oak_rgb_camera(), RenderConfig{});
  const PinholeCamera& camera = renderer.camera();
  const Rigid3d& pose = s.trajectory[200].world_from_camera;
  const RenderedFrame frame = renderer.render(s.roadway.world, pose, 200);
  int valid = 0, dropped = 0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const float z = frame.depth_m.at<float>(v, u), ideal = frame.ideal_depth_m.at<float>(v, u);
      if (z == 0.0f) {
        ++dropped;
        continue;
      }
      ++valid;
      const DepthSensorConfig& d = renderer.config().depth;
      ASSERT_LE(ideal, d.max_range_m);
      // 3.47 sigma bounds the noise draw; quantization adds half a step.
      const double step = ideal * ideal / (camera.fx * d.baseline_m * d.subpixel_levels);
      ASSERT_NEAR(z, ideal,
                  3.5 * ideal * ideal * d.disparity_noise_px / (camera.fx * d.baseline_m) + step);
    }
  }
  EXPECT_GT(valid, camera.width * camera.height / 2);
  EXPECT_GT(dropped, 0);
}

TEST(SimRender, NoiseStatisticsMatchTheModel) {
  const DepthSensorConfig sensor;
  const double focal = oak_rgb_camera().fx;
  for (const double z : {1.0, 3.0, 6.0}) {
    double sum = 0.0, sum2 = 0.0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
      const double e =
          sensor_depth(sensor, focal, z, gaussian_like(hash_key(1, 2, i)), 1.0f, 0.0) - z;
      sum += e;
      sum2 += e * e;
    }
    const double mean = sum / n, sigma = std::sqrt(sum2 / n - mean * mean);
    const double model = depth_sigma_m(sensor, focal, z);
    EXPECT_NEAR(sigma / model, 1.0, 0.05) << "z " << z;
    EXPECT_LT(std::abs(mean), 0.1 * model + 2e-3 * z * z / (focal * sensor.baseline_m)) << z;
  }
  // Doubling the distance quadruples the noise.
  EXPECT_NEAR(depth_sigma_m(sensor, focal, 4.0) / depth_sigma_m(sensor, focal, 2.0), 4.0, 1e-12);
  EXPECT_EQ(sensor_depth(sensor, focal, 9.5, 0.0f, 1.0f, 0.0), 0.0f);
  EXPECT_EQ(sensor_depth(sensor, focal, 0.1, 0.0f, 1.0f, 0.0), 0.0f);
  EXPECT_EQ(sensor_depth(sensor, focal, 3.0, 0.0f, 0.2f, 0.5), 0.0f);
}

TEST(SimRender, SameSeedSameImagesOtherSeedOtherImages) {
  const Scene s = scene(30.0, 13);
  RenderConfig config;
  config.dust_density = 0.5;
  config.lighting = Lighting::kUneven;
  const Rigid3d& pose = s.trajectory[100].world_from_camera;
  const RenderedFrame a = Renderer(oak_rgb_camera(), config).render(s.roadway.world, pose, 100);
  const RenderedFrame b = Renderer(oak_rgb_camera(), config).render(s.roadway.world, pose, 100);
  EXPECT_EQ(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.depth_m, b.depth_m, cv::NORM_INF), 0.0);
  config.seed = 14;
  const RenderedFrame c = Renderer(oak_rgb_camera(), config).render(s.roadway.world, pose, 100);
  EXPECT_GT(cv::norm(a.rgb, c.rgb, cv::NORM_L1), 0.0);
  EXPECT_EQ(cv::norm(a.ideal_depth_m, c.ideal_depth_m, cv::NORM_INF), 0.0);
}

TEST(SimRender, DustAddsNearReturnsAndDarkLightingDarkens) {
  const Scene s = scene(30.0, 15);
  const Rigid3d& pose = s.trajectory[60].world_from_camera;
  RenderConfig dusty;
  dusty.dust_density = 1.0;
  const RenderedFrame clear =
      Renderer(oak_rgb_camera(), RenderConfig{}).render(s.roadway.world, pose, 60);
  const RenderedFrame dust = Renderer(oak_rgb_camera(), dusty).render(s.roadway.world, pose, 60);
  auto near_returns = [](const RenderedFrame& f) {
    int n = 0;
    for (int v = 0; v < f.depth_m.rows; ++v) {
      for (int u = 0; u < f.depth_m.cols; ++u) {
        const float z = f.depth_m.at<float>(v, u);
        if (z > 0.0f && z < 0.6f * f.ideal_depth_m.at<float>(v, u)) ++n;
      }
    }
    return n;
  };
  EXPECT_EQ(near_returns(clear), 0);
  EXPECT_GT(near_returns(dust), 2000);
  RenderConfig dark;
  dark.lighting = Lighting::kDark;
  const RenderedFrame dim = Renderer(oak_rgb_camera(), dark).render(s.roadway.world, pose, 60);
  EXPECT_LT(cv::mean(dim.rgb)[0], 0.5 * cv::mean(clear.rgb)[0]);
}

// The renderer tests each tile's rays only against the obstacles in the tile's
// view cone and nearer than its farthest roadway hit; a brute-force cast
// against every obstacle of the world must find the same surfaces.
TEST(SimRender, TileCullingKeepsEveryObstacleHit) {
  const Scene s = scene(60.0, 17);
  const Renderer renderer(oak_rgb_camera(), RenderConfig{});
  const PinholeCamera& camera = renderer.camera();
  const World& world = s.roadway.world;
  int obstacle_pixels = 0;
  for (std::size_t i = 0; i < s.trajectory.size(); i += 250) {
    const Rigid3d& pose = s.trajectory[i].world_from_camera;
    const RenderedFrame frame = renderer.render(world, pose, i);
    const std::vector<int> start = world.cells_containing(pose.translation());
    for (int v = 0; v < camera.height; v += 2) {
      for (int u = 0; u < camera.width; u += 2) {
        const Eigen::Vector3d ray((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
        const Eigen::Vector3d d = pose.rotation_matrix() * ray.normalized();
        const Hit all = world.cast(pose.translation(), d);
        ASSERT_TRUE(all.valid());
        // Obstacles beyond 30 m are never drawn (far past the 9 m sensor range).
        if (all.t > 20.0) continue;
        const double z = all.t / ray.norm();
        ASSERT_NEAR(frame.ideal_depth_m.at<float>(v, u), z, 1e-6 * z + 1e-6)
            << "frame " << i << " pixel " << u << "," << v;
        if (all.t < world.cast_roadway(pose.translation(), d, start).t) ++obstacle_pixels;
      }
    }
  }
  // Pipes, cables, rails and the slot obstacles fill a good part of every view.
  EXPECT_GT(obstacle_pixels, 10000);
}

TEST(SimRender, ImagesDoNotDependOnTheThreadCount) {
  const Scene s = scene(30.0, 18);
  RenderConfig config;
  config.dust_density = 0.4;
  config.motion_blur_samples = 3;
  const Renderer renderer(oak_rgb_camera(), config);
  const Rigid3d& pose = s.trajectory[90].world_from_camera;
  const Rigid3d& previous = s.trajectory[89].world_from_camera;
  const PinholeCamera left = oak_stereo_pair().left;
  RenderedFrame one;
  cv::Mat mono_one;
  tbb::task_arena(1).execute([&] {
    one = renderer.render(s.roadway.world, pose, 90, &previous);
    mono_one = renderer.render_mono(s.roadway.world, left, pose, pose, true, 90, 101);
  });
  const RenderedFrame many = renderer.render(s.roadway.world, pose, 90, &previous);
  const cv::Mat mono_many = renderer.render_mono(s.roadway.world, left, pose, pose, true, 90, 101);
  EXPECT_EQ(cv::norm(one.rgb, many.rgb, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(one.depth_m, many.depth_m, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(one.ideal_depth_m, many.ideal_depth_m, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(mono_one, mono_many, cv::NORM_INF), 0.0);
}

TEST(SimRender, BadRenderSettingsAreRejected) {
  RenderConfig config;
  config.dust_density = 1.5;
  EXPECT_THROW(Renderer(oak_rgb_camera(), config), InputError);
  config.dust_density = 0.0;
  config.texture_contrast = -0.1;
  EXPECT_THROW(Renderer(oak_rgb_camera(), config), InputError);
}

}  // namespace
}  // namespace minemap::sim
