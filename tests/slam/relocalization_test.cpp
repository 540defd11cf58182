#include "minemap/slam/relocalization.hpp"

#include <gtest/gtest.h>

#include "synthetic_scene.hpp"

namespace minemap::slam {
namespace {

TEST(SolvePnpRansac, RecoversThePoseDespiteOutliers) {
  const RgbdCamera camera = test::test_camera();
  const test::Scene scene = test::random_scene(300, 61);
  const Rigid3d truth = test::pose_from(0.2, -0.1, 0.3, {0.3, -0.1, 0.2});
  std::vector<std::size_t> point_of_feature;
  const Frame frame = test::render_frame(scene, truth, camera, 0.5, 0, 4, &point_of_feature);
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> pixels;
  for (std::size_t f = 0; f < frame.size(); ++f) {
    points.push_back(scene.points_world[point_of_feature[f]]);
    // Every fourth correspondence is wrong.
    pixels.push_back(f % 4 == 0 ? Eigen::Vector2d(50.0 + static_cast<double>((f * 37) % 500),
                                                  60.0 + static_cast<double>((f * 53) % 380))
                                : frame.features[f].pixel);
  }
  const std::optional<PnpResult> result = solve_pnp_ransac(points, pixels, camera, {});
  ASSERT_TRUE(result.has_value());
  EXPECT_LT(test::translation_error(result->camera_from_world, truth), 0.02);
  EXPECT_LT(rotation_angle_rad(result->camera_from_world * truth.inverse()), 0.01);
  EXPECT_GT(result->inliers, static_cast<int>(0.7 * static_cast<double>(frame.size())));
  EXPECT_FALSE(solve_pnp_ransac({}, {}, camera, {}).has_value());
}

TEST(Relocalize, FindsThePoseOfAFrameAgainstAKeyframe) {
  const RgbdCamera camera = test::test_camera();
  const test::Scene scene = test::random_scene(600, 62);
  MapStore map;
  std::vector<std::size_t> point_of_feature;
  const KeyFrameId kf = map.add_keyframe(
      test::render_frame(scene, Rigid3d(), camera, 0.0, 0, 1, &point_of_feature), Rigid3d());
  std::vector<MapPointId> ids;
  for (const Eigen::Vector3d& p : scene.points_world) ids.push_back(map.add_map_point(p, kf));
  for (std::size_t f = 0; f < point_of_feature.size(); ++f)
    map.add_observation(ids[point_of_feature[f]], kf, static_cast<int>(f));
  for (MapPointId p : ids) {
    if (map.has_point(p)) map.update_point_statistics(p);
  }
  const Rigid3d truth = test::pose_from(0.1, 0.2, -0.1, {0.2, 0.1, 0.1});
  const Frame frame = test::render_frame(scene, truth, camera, 0.7, 12, 2);
  const std::optional<PoseEstimate> estimate = relocalize(frame, map, camera, {}, {});
  ASSERT_TRUE(estimate.has_value());
  EXPECT_EQ(estimate->keyframe, kf);
  EXPECT_LT(test::translation_error(estimate->camera_from_world, truth), 0.01);
  EXPECT_GE(estimate->inliers, 50);
  // A frame of unrelated descriptors is not relocalized.
  const Frame stranger = test::render_frame(test::random_scene(600, 99), truth, camera, 0.7, 0, 3);
  EXPECT_FALSE(relocalize(stranger, map, camera, {}, {}).has_value());
}

}  // namespace
}  // namespace minemap::slam
