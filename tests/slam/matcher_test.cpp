#include "minemap/slam/matcher.hpp"

#include <gtest/gtest.h>

#include "synthetic_scene.hpp"

namespace minemap::slam {
namespace {

TEST(SearchByProjection, FindsTheTrueFeaturesNearAPredictedPose) {
  const RgbdCamera camera = test::test_camera();
  const test::Scene scene = test::random_scene(600, 21);
  const Rigid3d truth = test::pose_from(0.02, -0.03, 0.01, {0.05, 0.02, -0.03});
  std::vector<std::size_t> point_of_feature;
  const Frame frame = test::render_frame(scene, truth, camera, 0.5, 10, 3, &point_of_feature);
  std::vector<ProjectionQuery> queries;
  for (std::size_t i = 0; i < scene.points_world.size(); ++i) {
    queries.push_back({static_cast<MapPointId>(i), scene.points_world[i], scene.descriptors[i], 0,
                       1, 15.0, std::nullopt});
  }
  // Predicted 1 degree and 2 cm off: the window absorbs it.
  const Rigid3d predicted = test::pose_from(0.0, 0.017, 0.0, {0.02, 0.0, 0.0}) * truth;
  std::vector<MapPointId> matches(frame.size(), kNoId);
  const int found = search_by_projection(frame, predicted, camera, queries, {}, matches);
  EXPECT_GT(found, 0.8 * static_cast<double>(frame.size()));
  int correct = 0;
  for (std::size_t f = 0; f < frame.size(); ++f) {
    if (matches[f] != kNoId)
      correct += matches[f] == static_cast<MapPointId>(point_of_feature[f]) ? 1 : 0;
  }
  EXPECT_EQ(correct, found);
}

TEST(MatchByDescriptor, MatchesAKeyframeToAFrameWithoutAPose) {
  const RgbdCamera camera = test::test_camera();
  const test::Scene scene = test::random_scene(400, 22);
  KeyFrame kf;
  std::vector<std::size_t> kf_points;
  kf.frame = test::render_frame(scene, Rigid3d(), camera, 0.0, 5, 1, &kf_points);
  for (std::size_t f = 0; f < kf_points.size(); ++f)
    kf.points.push_back(static_cast<MapPointId>(kf_points[f]));
  std::vector<std::size_t> frame_points;
  const Frame frame = test::render_frame(scene, test::pose_from(0.3, 0.1, 0.0, {0.2, 0.0, 0.1}),
                                         camera, 1.0, 15, 2, &frame_points);
  const std::vector<MapPointId> matches = match_by_descriptor(kf, frame, {});
  int found = 0, correct = 0;
  for (std::size_t f = 0; f < frame.size(); ++f) {
    if (matches[f] == kNoId) continue;
    ++found;
    correct += matches[f] == static_cast<MapPointId>(frame_points[f]) ? 1 : 0;
  }
  EXPECT_GT(found, 0.5 * static_cast<double>(frame.size()));
  EXPECT_EQ(correct, found);
}

TEST(InconsistentRotations, DropsMatchesOutsideTheDominantAngleDifferences) {
  std::vector<float> differences(100, 0.5f);
  differences[10] = 2.5f;
  differences[20] = -1.0f;
  for (int i = 30; i < 40; ++i) differences[static_cast<std::size_t>(i)] = 0.52f;  // same bin
  EXPECT_EQ(inconsistent_rotations(differences), (std::vector<std::size_t>{10, 20}));
}

}  // namespace
}  // namespace minemap::slam
