#include "minemap/slam/bundle_adjustment.hpp"

#include <gtest/gtest.h>

#include <map>

#include "minemap/slam/local_mapping.hpp"
#include "synthetic_scene.hpp"

namespace minemap::slam {
namespace {

TEST(ObservationCost, ClosedFormJacobianMatchesNumericalDerivative) {
  const RgbdCamera camera = test::test_camera();
  Feature feature;
  feature.pixel = {310.0, 240.0};
  const Rigid3d pose = test::pose_from(0.1, 0.2, -0.1, {0.1, -0.2, 0.3});
  for (bool with_depth : {false, true}) {
    feature.depth_m = with_depth ? 2.0 : -1.0;
    feature.u_right = with_depth ? 290.0 : -1.0;
    const auto cost = make_observation_cost(feature, 0.7, camera);
    // Three residuals with or without depth (one row block size for Ceres' Schur kernels).
    const int residuals = 3;
    ASSERT_EQ(cost->num_residuals(), residuals);
    std::array<double, 4> q{pose.rotation().x(), pose.rotation().y(), pose.rotation().z(),
                            pose.rotation().w()};
    std::array<double, 3> t{pose.translation().x(), pose.translation().y(), pose.translation().z()};
    std::array<double, 3> x{0.3, -0.2, 2.4};
    std::array<double*, 3> blocks{q.data(), t.data(), x.data()};
    const std::array<int, 3> sizes{4, 3, 3};
    std::array<std::vector<double>, 3> jacobians;
    std::array<double*, 3> jacobian_ptrs{};
    for (std::size_t b = 0; b < 3; ++b) {
      jacobians[b].resize(static_cast<std::size_t>(residuals * sizes[b]));
      jacobian_ptrs[b] = jacobians[b].data();
    }
    std::array<double, 3> r{};
    ASSERT_TRUE(cost->Evaluate(blocks.data(), r.data(), jacobian_ptrs.data()));
    if (!with_depth) {
      EXPECT_EQ(r[2], 0.0);
      for (std::size_t b = 0; b < 3; ++b) {
        for (int k = 0; k < sizes[b]; ++k) EXPECT_EQ(jacobians[b][2 * sizes[b] + k], 0.0);
      }
    }
    const double h = 1e-6;
    for (std::size_t b = 0; b < 3; ++b) {
      for (int k = 0; k < sizes[b]; ++k) {
        std::array<double, 3> plus{}, minus{};
        const double saved = blocks[b][k];
        blocks[b][k] = saved + h;
        cost->Evaluate(blocks.data(), plus.data(), nullptr);
        blocks[b][k] = saved - h;
        cost->Evaluate(blocks.data(), minus.data(), nullptr);
        blocks[b][k] = saved;
        for (int row = 0; row < residuals; ++row) {
          const double numeric =
              (plus[static_cast<std::size_t>(row)] - minus[static_cast<std::size_t>(row)]) /
              (2 * h);
          EXPECT_NEAR(jacobians[b][static_cast<std::size_t>(row * sizes[b] + k)], numeric,
                      1e-5 * (1 + std::abs(numeric)))
              << "block " << b << " parameter " << k << " residual " << row;
        }
      }
    }
  }
}

// Four keyframes looking at a common scene; the observations are exact.
struct BaScene {
  MapStore map;
  std::vector<Rigid3d> truth;
  test::Scene scene = test::random_scene(300, 31);
  std::vector<MapPointId> points;

  BaScene() {
    const RgbdCamera camera = test::test_camera();
    for (int k = 0; k < 4; ++k) {
      truth.push_back(
          test::pose_from(0.02 * k, -0.03 * k, 0.01 * k, {-0.15 * k, 0.05 * k, 0.02 * k}));
      std::vector<std::size_t> point_of_feature;
      const KeyFrameId id = map.add_keyframe(
          test::render_frame(scene, truth.back(), camera, 0.0, 0, 7, &point_of_feature),
          truth.back());
      if (k == 0) points.assign(scene.points_world.size(), kNoId);
      for (std::size_t f = 0; f < point_of_feature.size(); ++f) {
        MapPointId& point = points[point_of_feature[f]];
        if (point == kNoId) point = map.add_map_point(scene.points_world[point_of_feature[f]], id);
      }
      for (std::size_t f = 0; f < point_of_feature.size(); ++f) {
        map.add_observation(points[point_of_feature[f]], id, static_cast<int>(f));
      }
      map.update_connections(id);
    }
    std::erase(points, kNoId);
  }
};

TEST(LocalBundleAdjustment, ConvergesBackToTheTruthFromPerturbedPosesAndPoints) {
  BaScene s;
  const RgbdCamera camera = test::test_camera();
  std::mt19937 random(3);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (KeyFrameId k = 1; k < 4; ++k) {
    const Rigid3d offset = test::pose_from(noise(random), noise(random), noise(random),
                                           {noise(random), noise(random), noise(random)});
    s.map.set_keyframe_pose(k, offset * s.truth[static_cast<std::size_t>(k)]);
  }
  for (MapPointId p : s.points) {
    s.map.set_point_position(p, s.map.point(p).position_world +
                                    Eigen::Vector3d(noise(random), noise(random), noise(random)));
    s.map.update_point_statistics(p);
  }
  LocalBundleAdjustmentConfig config;
  config.first_iterations = 10;
  config.second_iterations = 20;
  const LocalBundleAdjustmentResult result = local_bundle_adjustment(s.map, 3, camera, config);
  EXPECT_EQ(result.keyframes, 3);  // the root is held fixed as the gauge
  EXPECT_EQ(result.fixed_keyframes, 1);
  EXPECT_LT(result.final_cost, 1e-3 * result.initial_cost);
  for (KeyFrameId k = 1; k < 4; ++k) {
    const Rigid3d& estimate = s.map.keyframe(k).camera_from_world;
    EXPECT_LT(test::translation_error(estimate, s.truth[static_cast<std::size_t>(k)]), 1e-3) << k;
    EXPECT_LT(rotation_angle_rad(estimate * s.truth[static_cast<std::size_t>(k)].inverse()), 1e-3)
        << k;
  }
  EXPECT_TRUE(s.map.invariant_violations().empty());
}

TEST(LocalMapping, CullsAKeyframeWhosePointsOthersSee) {
  // Five keyframes from nearly the same place: the middle ones are redundant.
  const RgbdCamera camera = test::test_camera();
  const test::Scene scene = test::random_scene(300, 41);
  MapStore map;
  LocalMapper mapper(LocalMappingConfig{}, camera);
  std::map<std::size_t, MapPointId> point_of_scene;  // made by the first keyframe
  int culled = 0;
  for (int k = 0; k < 5; ++k) {
    const Rigid3d pose = test::pose_from(0.0, 0.0, 0.0, {-0.01 * k, 0.0, 0.0});
    std::vector<std::size_t> point_of_feature;
    Frame frame = test::render_frame(scene, pose, camera, 0.3, 3,
                                     static_cast<std::uint32_t>(50 + k), &point_of_feature);
    std::vector<MapPointId> matches(frame.size(), kNoId);
    if (k > 0) {
      // Tracking found every point again (the first keyframe made one point per feature).
      for (std::size_t f = 0; f < matches.size(); ++f) {
        const auto it = point_of_scene.find(point_of_feature[f]);
        if (it != point_of_scene.end() && map.has_point(it->second)) matches[f] = it->second;
      }
    }
    const LocalMappingStats stats = mapper.process(map, std::move(frame), pose, matches, k == 0);
    if (k == 0) {
      for (std::size_t f = 0; f < point_of_feature.size(); ++f) {
        point_of_scene[point_of_feature[f]] = map.keyframe(stats.keyframe).points[f];
      }
    }
    culled += stats.culled_keyframes;
    EXPECT_TRUE(map.invariant_violations().empty()) << k;
  }
  EXPECT_GE(culled, 1);
  EXPECT_TRUE(map.has_keyframe(0));
  EXPECT_TRUE(map.has_keyframe(4));
  for (KeyFrameId k = 0; k < 5; ++k) EXPECT_TRUE(map.world_from_keyframe(k).has_value());
}

}  // namespace
}  // namespace minemap::slam
