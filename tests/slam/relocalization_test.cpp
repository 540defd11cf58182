#include "minemap/slam/relocalization.hpp"

#include <gtest/gtest.h>

#include "minemap/slam/tracking.hpp"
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

namespace minemap::slam {
namespace {

// Two places of a roadway that look alike (a steel set every metre): place B, 20 m along x,
// holds the points of place A with the same descriptors, and 150 more. Keyframe A sees A,
// keyframe B sees B.
struct AliasedPlaces {
  RgbdCamera camera = test::test_camera();
  test::Scene a = test::random_scene(400, 71);
  test::Scene b;
  Rigid3d camera_at_a;  // camera_from_world
  Rigid3d camera_at_b = Rigid3d(Eigen::Quaterniond::Identity(), {-20.0, 0.0, 0.0});
  MapStore map;

  AliasedPlaces() {
    b = a;
    const test::Scene extra = test::random_scene(150, 72);
    b.points_world.insert(b.points_world.end(), extra.points_world.begin(),
                          extra.points_world.end());
    b.descriptors.insert(b.descriptors.end(), extra.descriptors.begin(), extra.descriptors.end());
    for (Eigen::Vector3d& p : b.points_world) p.x() += 20.0;
    add_keyframe(a, camera_at_a, 1);
    add_keyframe(b, camera_at_b, 2);
  }
  void add_keyframe(const test::Scene& scene, const Rigid3d& pose, std::uint32_t seed) {
    std::vector<std::size_t> point_of_feature;
    Frame frame = test::render_frame(scene, pose, camera, 0.0, 0, seed, &point_of_feature);
    frame.timestamp_s = -1.0;
    const KeyFrameId kf = map.add_keyframe(std::move(frame), pose);
    std::vector<MapPointId> ids;
    for (const Eigen::Vector3d& p : scene.points_world) ids.push_back(map.add_map_point(p, kf));
    for (std::size_t f = 0; f < point_of_feature.size(); ++f)
      map.add_observation(ids[point_of_feature[f]], kf, static_cast<int>(f));
    for (MapPointId p : ids) {
      if (map.has_point(p) && !map.point(p).observations.empty()) map.update_point_statistics(p);
    }
  }
  // The view from place A that also shows B's extra points: it matches keyframe B best.
  [[nodiscard]] Frame ambiguous_view(double timestamp_s, std::uint32_t seed) const {
    test::Scene seen = b;
    for (Eigen::Vector3d& p : seen.points_world) p.x() -= 20.0;
    Frame frame = test::render_frame(seen, camera_at_a, camera, 0.5, 4, seed);
    frame.index = static_cast<std::size_t>(seed);
    frame.timestamp_s = timestamp_s;
    return frame;
  }
  [[nodiscard]] Frame view_of_a(double timestamp_s, std::uint32_t seed) const {
    Frame frame = test::render_frame(a, camera_at_a, camera, 0.5, 4, seed);
    frame.index = static_cast<std::size_t>(seed);
    frame.timestamp_s = timestamp_s;
    return frame;
  }
  [[nodiscard]] Frame stranger(double timestamp_s, std::uint32_t seed) const {
    Frame frame =
        test::render_frame(test::random_scene(400, 99), camera_at_a, camera, 0.5, 0, seed);
    frame.index = static_cast<std::size_t>(seed);
    frame.timestamp_s = timestamp_s;
    return frame;
  }
};

double distance_from(const Rigid3d& estimate, const Rigid3d& truth) {
  return test::translation_error(estimate, truth);
}

TEST(RelocalizeWithin, RefusesAVerifiedPoseOutsideTheBoundAndTriesTheNextCandidate) {
  AliasedPlaces places;
  const Frame frame = places.ambiguous_view(0.0, 10);
  // Unbounded, keyframe B wins (more matches) and puts the camera 20 m from where it is.
  const Relocalization free =
      relocalize_within(frame, places.map, places.camera, {}, {}, nullptr, std::nullopt);
  ASSERT_TRUE(free.estimate.has_value());
  EXPECT_EQ(free.estimate->keyframe, 1);
  EXPECT_NEAR(distance_from(free.estimate->camera_from_world, places.camera_at_a), 20.0, 0.05);
  EXPECT_EQ(free.refused, 0);
  // Bounded around place A, B's pose is refused and A's taken.
  const Relocalization bounded = relocalize_within(
      frame, places.map, places.camera, {}, {}, nullptr, PoseBound{places.camera_at_a, 2.0, 30.0});
  ASSERT_TRUE(bounded.estimate.has_value());
  EXPECT_EQ(bounded.estimate->keyframe, 0);
  EXPECT_LT(distance_from(bounded.estimate->camera_from_world, places.camera_at_a), 0.05);
  EXPECT_EQ(bounded.refused, 1);
  ASSERT_TRUE(bounded.first_refused.has_value());
  EXPECT_EQ(bounded.first_refused->keyframe, 1);
  // A bound that holds neither: nothing, two refused.
  const Rigid3d elsewhere(Eigen::Quaterniond::Identity(), {0.0, 0.0, -50.0});
  const Relocalization none = relocalize_within(frame, places.map, places.camera, {}, {}, nullptr,
                                                PoseBound{elsewhere, 2.0, 30.0});
  EXPECT_FALSE(none.estimate.has_value());
  EXPECT_EQ(none.refused, 2);
}

TEST(PoseBound, BoundsTheCameraCentreAndTheTurn) {
  const Rigid3d at = test::pose_from(0.0, 0.0, 0.3, {1.0, 2.0, 3.0});
  const PoseBound bound{at, 1.0, 10.0};
  EXPECT_TRUE(bound.contains(at));
  const Rigid3d moved = at * Rigid3d(Eigen::Quaterniond::Identity(), {0.0, 0.0, 0.9});
  EXPECT_TRUE(bound.contains(moved));  // 0.9 m along the old camera's axis
  EXPECT_FALSE(bound.contains(at * Rigid3d(Eigen::Quaterniond::Identity(), {0.0, 1.1, 0.0})));
  EXPECT_TRUE(bound.contains(test::pose_from(0.0, 0.0, 0.3 + 9.0 * M_PI / 180.0, {1.0, 2.0, 3.0})));
  EXPECT_FALSE(
      bound.contains(test::pose_from(0.0, 0.0, 0.3 + 11.0 * M_PI / 180.0, {1.0, 2.0, 3.0})));
}

// Tracking: lost for a moment, the camera cannot be 20 m away; lost for long, it can.
TEST(Tracker, RelocalizesOnlyWhereTheCameraCanHaveMovedSinceItWasLost) {
  for (const double lost_s : {0.2, 10.0}) {
    AliasedPlaces places;
    Tracker tracker(TrackingConfig{}, places.camera);
    const TrackingResult first = tracker.track(places.view_of_a(0.0, 20), places.map);
    ASSERT_NE(first.state, TrackingState::kLost);
    ASSERT_LT(distance_from(first.camera_from_world, places.camera_at_a), 0.05);
    EXPECT_EQ(tracker.track(places.stranger(0.1, 21), places.map).state, TrackingState::kLost);
    const TrackingResult again = tracker.track(places.ambiguous_view(lost_s, 22), places.map);
    ASSERT_EQ(again.state, TrackingState::kRelocalized) << "lost for " << lost_s << " s";
    if (lost_s < 1.0) {
      // 1 m + 6 m/s x 0.2 s: keyframe B's pose 20 m away is refused.
      EXPECT_EQ(again.relocalizations_refused, 1);
      EXPECT_NEAR(again.refused_distance_m, 20.0, 0.1);
      EXPECT_LT(distance_from(again.camera_from_world, places.camera_at_a), 0.05);
    } else {
      // 61 m after 10 s: B's pose is possible, and it has the most matches.
      EXPECT_EQ(again.relocalizations_refused, 0);
      EXPECT_NEAR(distance_from(again.camera_from_world, places.camera_at_a), 20.0, 0.1);
    }
  }
}

}  // namespace
}  // namespace minemap::slam
