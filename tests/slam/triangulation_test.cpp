#include "minemap/slam/triangulation.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "synthetic_scene.hpp"

namespace minemap::slam {
namespace {

// The frame without depth, so that every point has to come from two views.
Frame without_depth(Frame frame) {
  for (Feature& f : frame.features) {
    f.depth_m = -1.0;
    f.u_right = -1.0;
  }
  return frame;
}

struct TwoViews {
  test::Scene scene = test::random_scene(400, 11);
  RgbdCamera camera = test::test_camera();
  MapStore map;
  KeyFrameId a = kNoId, b = kNoId;
  std::vector<std::size_t> scene_of_a, scene_of_b;  // scene index per feature

  TwoViews(const Rigid3d& pose_a, const Rigid3d& pose_b, double sigma_px, bool depth) {
    Frame fa = test::render_frame(scene, pose_a, camera, sigma_px, 4, 1, &scene_of_a);
    Frame fb = test::render_frame(scene, pose_b, camera, sigma_px, 4, 2, &scene_of_b);
    a = map.add_keyframe(depth ? fa : without_depth(fa), pose_a);
    b = map.add_keyframe(depth ? fb : without_depth(fb), pose_b);
  }

  // The feature of b that sees the scene point of feature i of a, or -1.
  [[nodiscard]] int same_point_in_b(int i) const {
    const auto it =
        std::find(scene_of_b.begin(), scene_of_b.end(), scene_of_a[static_cast<std::size_t>(i)]);
    return it == scene_of_b.end() ? -1 : static_cast<int>(it - scene_of_b.begin());
  }

  // Ties the keyframes in the covisibility graph with 30 shared points.
  void connect() {
    int shared = 0;
    for (int i = 0; i < static_cast<int>(scene_of_a.size()) && shared < 30; ++i) {
      const int j = same_point_in_b(i);
      if (j < 0) continue;
      const MapPointId p =
          map.add_map_point(scene.points_world[scene_of_a[static_cast<std::size_t>(i)]], a);
      map.add_observation(p, a, i);
      map.add_observation(p, b, j);
      map.update_point_statistics(p);
      ++shared;
    }
    map.update_connections(b);
  }
};

const Rigid3d kPoseA = test::pose_from(0.0, 0.0, 0.0, {0.0, 0.0, 0.0});
// 0.5 m to the side, turned towards the scene.
const Rigid3d kPoseB = test::pose_from(0.02, -0.1, 0.01, {-0.5, 0.05, 0.1});

TEST(Triangulation, LinearTriangulationOfExactRaysIsExact) {
  const Eigen::Vector3d point(0.4, -0.3, 3.2);
  const Eigen::Vector3d in_a = kPoseA * point, in_b = kPoseB * point;
  const std::optional<Eigen::Vector3d> x =
      triangulate_linear(kPoseA, in_a / in_a.z(), kPoseB, in_b / in_b.z());
  ASSERT_TRUE(x.has_value());
  EXPECT_LT((*x - point).norm(), 1e-9);
}

TEST(Triangulation, DescriptorMatchesAlongEpipolarLinesAreCorrect) {
  TwoViews views(kPoseA, kPoseB, 0.5, false);
  const std::vector<FeaturePair> matches = match_for_triangulation(
      views.map.keyframe(views.a), views.map.keyframe(views.b), views.camera, {});
  int visible_in_both = 0;
  for (int i = 0; i < static_cast<int>(views.scene_of_a.size()); ++i) {
    visible_in_both += views.same_point_in_b(i) >= 0 ? 1 : 0;
  }
  ASSERT_GT(visible_in_both, 200);
  EXPECT_GT(static_cast<int>(matches.size()), 0.9 * visible_in_both);
  for (const FeaturePair& m : matches) EXPECT_EQ(m.second, views.same_point_in_b(m.first));
}

TEST(Triangulation, NewPointsLieOnTheTrueScenePoints) {
  TwoViews views(kPoseA, kPoseB, 0.5, false);
  views.connect();
  const std::vector<MapPointId> created =
      triangulate_new_points(views.map, views.b, views.camera, {});
  ASSERT_GT(created.size(), 150u);
  std::vector<double> relative_errors;
  for (MapPointId p : created) {
    const MapPoint& point = views.map.point(p);
    ASSERT_EQ(point.observations.size(), 2u);
    const int feature_a = point.observations.at(views.a);
    const int feature_b = point.observations.at(views.b);
    EXPECT_EQ(feature_b, views.same_point_in_b(feature_a));
    const Eigen::Vector3d truth =
        views.scene.points_world[views.scene_of_a[static_cast<std::size_t>(feature_a)]];
    relative_errors.push_back((point.position_world - truth).norm() / truth.norm());
  }
  std::sort(relative_errors.begin(), relative_errors.end());
  EXPECT_LT(relative_errors[relative_errors.size() / 2], 0.01);
  EXPECT_LT(relative_errors.back(), 0.06);
  EXPECT_TRUE(views.map.invariant_violations().empty());
}

TEST(Triangulation, WrongMatchesAreRejectedByTheGeometricChecks) {
  TwoViews views(kPoseA, kPoseB, 0.3, false);
  const KeyFrame& a = views.map.keyframe(views.a);
  const KeyFrame& b = views.map.keyframe(views.b);
  int tried = 0, accepted = 0;
  for (int i = 0; i < static_cast<int>(a.frame.size()); i += 3) {
    const int j = views.same_point_in_b(i);
    if (j < 0) continue;
    const int wrong = (j + 17) % static_cast<int>(b.frame.size());
    ++tried;
    accepted += triangulate_match(a, b, {i, wrong}, views.camera, {}) ? 1 : 0;
  }
  ASSERT_GT(tried, 50);
  EXPECT_LT(accepted, tried / 20);
}

TEST(Triangulation, InconsistentOctavesAreRejected) {
  TwoViews views(kPoseA, kPoseB, 0.0, false);
  MapStore& map = views.map;
  KeyFrame b = map.keyframe(views.b);
  const KeyFrame& a = map.keyframe(views.a);
  for (int i = 0; i < static_cast<int>(a.frame.size()); ++i) {
    const int j = views.same_point_in_b(i);
    if (j < 0) continue;
    ASSERT_TRUE(triangulate_match(a, b, {i, j}, views.camera, {}).has_value());
    // The same distance seen 1.2^5 = 2.5 times coarser: not the same feature scale.
    b.frame.features[static_cast<std::size_t>(j)].octave = 5;
    EXPECT_FALSE(triangulate_match(a, b, {i, j}, views.camera, {}).has_value());
    return;
  }
  FAIL() << "no common point";
}

TEST(Triangulation, WithoutParallaxOnlyDepthGivesAPoint) {
  // A pure rotation: the rays of a point meet anywhere along them.
  const Rigid3d turned = test::pose_from(0.0, 0.05, 0.0, {0.0, 0.0, 0.0});
  for (bool depth : {false, true}) {
    TwoViews views(kPoseA, turned, 0.0, depth);
    const KeyFrame& a = views.map.keyframe(views.a);
    const KeyFrame& b = views.map.keyframe(views.b);
    int tried = 0, accepted = 0;
    for (int i = 0; i < static_cast<int>(a.frame.size()); ++i) {
      const int j = views.same_point_in_b(i);
      if (j < 0) continue;
      ++tried;
      const auto x = triangulate_match(a, b, {i, j}, views.camera, {});
      if (!x) continue;
      ++accepted;
      const Eigen::Vector3d truth =
          views.scene.points_world[views.scene_of_a[static_cast<std::size_t>(i)]];
      EXPECT_LT((*x - truth).norm(), 1e-6);
    }
    ASSERT_GT(tried, 100);
    EXPECT_EQ(accepted, depth ? tried : 0);
    views.connect();
    EXPECT_TRUE(triangulate_new_points(views.map, views.b, views.camera, {}).empty())
        << "keyframes at one centre have no baseline";
  }
}

}  // namespace
}  // namespace minemap::slam
