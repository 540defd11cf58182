#include "minemap/slam/map_store.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "synthetic_scene.hpp"

namespace minemap::slam {
namespace {

// Three keyframes along x, each seeing all points of a scene; one map point per point.
struct SmallMap {
  MapStore map;
  test::Scene scene = test::random_scene(200, 11);
  std::vector<KeyFrameId> keyframes;
  std::vector<MapPointId> points;

  SmallMap() {
    const RgbdCamera camera = test::test_camera();
    for (int k = 0; k < 3; ++k) {
      const Rigid3d pose = test::pose_from(0.0, 0.0, 0.0, {-0.1 * k, 0.0, 0.0});
      std::vector<std::size_t> point_of_feature;
      Frame frame = test::render_frame(scene, pose, camera, 0.0, 0, 5, &point_of_feature);
      const KeyFrameId id = map.add_keyframe(std::move(frame), pose);
      keyframes.push_back(id);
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
    std::erase(points, kNoId);  // scene points no keyframe sees
    for (MapPointId p : points) map.update_point_statistics(p);
  }
};

TEST(MapStore, HandsOutUniqueIdsAndKeepsObservationsMirrored) {
  SmallMap m;
  EXPECT_EQ(m.keyframes, (std::vector<KeyFrameId>{0, 1, 2}));
  std::vector<MapPointId> ids = m.points;
  std::sort(ids.begin(), ids.end());
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(ids[i], static_cast<MapPointId>(i));
  EXPECT_GT(m.points.size(), 100u);
  EXPECT_TRUE(m.map.invariant_violations().empty());
  // Covisibility: every pair shares (nearly) all points; the tree hangs off the root.
  EXPECT_GT(m.map.keyframe(1).covisibility.at(0), 100);
  EXPECT_EQ(m.map.keyframe(0).parent, kNoId);
  EXPECT_NE(m.map.keyframe(2).parent, kNoId);
  EXPECT_EQ(m.map.best_covisible(2, 1).size(), 1u);
  // Statistics: viewing direction points from the cameras to the point.
  const MapPoint& p = m.map.point(m.points[0]);
  EXPECT_GT(
      p.viewing_direction.dot((p.position_world - m.map.keyframe(0).center_world()).normalized()),
      0.99);
  EXPECT_GT(p.max_distance_m, p.min_distance_m);
  EXPECT_EQ(m.map.observation_weight(m.points[0]), 2 * static_cast<int>(p.observations.size()));
}

TEST(MapStore, ErasingAKeyframeReparentsChildrenAndKeepsItsPose) {
  SmallMap m;
  const KeyFrameId middle = 1;
  const Rigid3d world_from_middle = m.map.keyframe(middle).camera_from_world.inverse();
  // Make the middle keyframe the parent of the last one, then erase it.
  ASSERT_TRUE(m.map.keyframe(2).parent == 0 || m.map.keyframe(2).parent == 1);
  m.map.erase_keyframe(middle);
  EXPECT_FALSE(m.map.has_keyframe(middle));
  EXPECT_TRUE(m.map.invariant_violations().empty());
  EXPECT_EQ(m.map.keyframe(2).parent, 0);
  // Moving the parent moves the erased keyframe with it.
  const Rigid3d shift = test::pose_from(0.0, 0.1, 0.0, {0.5, 0.0, 0.0});
  m.map.set_keyframe_pose(0, m.map.keyframe(0).camera_from_world * shift.inverse());
  const Rigid3d moved = *m.map.world_from_keyframe(middle);
  EXPECT_TRUE(moved.matrix().isApprox((shift * world_from_middle).matrix(), 1e-9));
  EXPECT_FALSE(m.map.world_from_keyframe(99).has_value());
  EXPECT_THROW(m.map.erase_keyframe(0), std::logic_error);
}

TEST(MapStore, ReplacingAndErasingPointsKeepsTheStoreConsistent) {
  SmallMap m;
  const MapPointId a = m.points[3], b = m.points[4];
  const std::size_t observations_b = m.map.point(b).observations.size();
  // b becomes a duplicate of a: keyframes that see both keep their own feature for a.
  m.map.replace_map_point(b, a);
  EXPECT_FALSE(m.map.has_point(b));
  EXPECT_GE(m.map.point(a).observations.size(), observations_b);
  m.map.erase_map_point(m.points[5]);
  for (KeyFrameId k : m.keyframes) m.map.erase_observation(m.points[6], k);
  EXPECT_FALSE(m.map.has_point(m.points[6]));  // its last observation took it
  EXPECT_TRUE(m.map.invariant_violations().empty());
  const std::size_t before = m.map.points().size();
  const MapPointId fresh = m.map.add_map_point(Eigen::Vector3d(0, 0, 2), 0);
  EXPECT_GT(fresh, *std::max_element(m.points.begin(), m.points.end()));  // ids are never reused
  EXPECT_EQ(m.map.points().size(), before + 1);
}

}  // namespace
}  // namespace minemap::slam
