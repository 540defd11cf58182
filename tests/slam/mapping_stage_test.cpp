// The threaded mode's mapping stage on a synthetic scene: keyframes in, snapshots out,
// tracking's counters applied, errors of the thread surfacing in the caller, and clean
// shutdown with work still queued.

#include "minemap/slam/mapping_stage.hpp"

#include <gtest/gtest.h>

#include "synthetic_scene.hpp"

namespace minemap::slam {
namespace {

struct Views {
  test::Scene scene = test::random_scene(600, 31);
  RgbdCamera camera = test::test_camera();
  std::vector<std::size_t> first_points, second_points;  // scene point per feature
  Frame first = test::render_frame(scene, Rigid3d(), camera, 0.0, 0, 1, &first_points);
  Rigid3d second_pose = test::pose_from(0.0, 0.05, 0.0, {0.1, 0.0, 0.0});
  Frame second = test::render_frame(scene, second_pose, camera, 0.3, 4, 2, &second_points);
};

MappingStage make_stage(const Views& v) {
  return MappingStage(MapStore(), LocalMapper({}, v.camera), KeyframeIndex(),
                      LoopCloser({}, v.camera));
}

KeyframeJob initial_job(const Views& v) {
  Frame frame = v.first;
  frame.index = 0;
  return {frame, Rigid3d(), {}, true, {}};
}

TEST(MappingStage, MapsQueuedKeyframesAndPublishesSnapshots) {
  const Views v;
  MappingStage stage = make_stage(v);
  EXPECT_TRUE(stage.accepts_keyframe());
  EXPECT_EQ(stage.push(initial_job(v)), 1u);
  std::unique_ptr<MapSnapshot> snapshot = stage.wait_snapshot(1);
  ASSERT_TRUE(snapshot);
  ASSERT_EQ(snapshot->map.keyframes().size(), 1u);
  EXPECT_EQ(snapshot->map.points().size(), v.first.size());
  ASSERT_EQ(snapshot->records.size(), 1u);
  EXPECT_EQ(snapshot->records[0].frame_index, 0u);
  EXPECT_TRUE(stage.accepts_keyframe());
  EXPECT_FALSE(stage.take_snapshot());  // nothing new

  // The second view, tracked against the snapshot: its matches by scene point, plus the
  // counters tracking incremented on its copy.
  const KeyFrame& kf = snapshot->map.keyframes().begin()->second;
  std::map<std::size_t, MapPointId> point_of_scene;
  for (std::size_t f = 0; f < v.first_points.size(); ++f)
    point_of_scene[v.first_points[f]] = kf.points[f];
  KeyframeJob job{
      v.second, v.second_pose, std::vector<MapPointId>(v.second.size(), kNoId), false, {}};
  job.frame.index = 5;
  for (std::size_t f = 0; f < v.second_points.size(); ++f) {
    if (const auto it = point_of_scene.find(v.second_points[f]); it != point_of_scene.end())
      job.matches[f] = it->second;
  }
  const MapPointId counted = kf.points[0];
  job.counters.push_back({counted, 3, 2});
  job.counters.push_back({123456, 1, 1});  // a point that does not exist is skipped
  EXPECT_EQ(stage.push(std::move(job)), 2u);
  snapshot = stage.wait_snapshot(2);
  ASSERT_TRUE(snapshot);
  EXPECT_EQ(snapshot->keyframes_inserted, 2u);
  ASSERT_EQ(snapshot->records.size(), 1u);
  EXPECT_EQ(snapshot->records[0].frame_index, 5u);
  const KeyFrameId second = snapshot->records[0].keyframe;
  ASSERT_TRUE(snapshot->map.has_keyframe(second));
  EXPECT_EQ(snapshot->map.keyframe(second).frame.index, 5u);
  int shared = 0;
  for (MapPointId p : snapshot->map.keyframe(second).points) {
    if (p != kNoId && snapshot->map.point(p).observations.size() == 2) ++shared;
  }
  EXPECT_GT(shared, 300);
  if (snapshot->map.has_point(counted)) {
    EXPECT_EQ(snapshot->map.point(counted).visible, 4);
    EXPECT_EQ(snapshot->map.point(counted).found, 3);
  }
  EXPECT_TRUE(snapshot->map.invariant_violations().empty());

  const MappingStage::Final final = stage.finish();
  EXPECT_EQ(final.map.keyframes().size(), snapshot->map.keyframes().size());
  ASSERT_EQ(final.records.size(), 2u);  // every keyframe, with its complete figures
  EXPECT_EQ(final.records[1].keyframe, second);
  EXPECT_TRUE(final.records[1].refined);  // nothing was waiting behind it
  EXPECT_GT(final.records[1].mapping_ms, 0.0);
  EXPECT_LE(final.records[1].insert_ms,
            final.records[1].wait_ms + final.records[1].mapping_ms + final.records[1].snapshot_ms);
}

TEST(MappingStage, AnErrorOnTheMappingThreadReachesTheCallerWithoutAHang) {
  const Views v;
  MappingStage stage = make_stage(v);
  stage.push(initial_job(v));
  const std::unique_ptr<MapSnapshot> snapshot = stage.wait_snapshot(1);
  // Matches for features the frame does not have: the store refuses them.
  const MapPointId p = snapshot->map.points().begin()->first;
  KeyframeJob bad{
      v.second, v.second_pose, std::vector<MapPointId>(v.second.size() + 10, p), false, {}};
  stage.push(std::move(bad));
  EXPECT_THROW((void)stage.wait_snapshot(2), std::exception);
  EXPECT_THROW(stage.push(initial_job(v)), std::exception);
  EXPECT_THROW((void)stage.finish(), std::exception);
}  // the destructor joins the ended thread

TEST(MappingStage, DestructionWithKeyframesQueuedJoinsPromptly) {
  const Views v;
  for (int run = 0; run < 5; ++run) {
    MappingStage stage = make_stage(v);
    for (int i = 0; i < 4; ++i) stage.push(initial_job(v));
  }  // each stage stops after the keyframe it is mapping; the rest are dropped
  SUCCEED();
}

}  // namespace
}  // namespace minemap::slam
