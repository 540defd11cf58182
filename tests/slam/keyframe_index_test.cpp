// The bag-of-words keyframe index on synthetic places: random scenes with random
// descriptors, each seen once as a keyframe; a second view of a place (other pose, pixel
// noise, flipped descriptor bits) must retrieve its keyframe.

#include "minemap/slam/keyframe_index.hpp"

#include <gtest/gtest.h>

#include "minemap/core/error.hpp"
#include "minemap/slam/relocalization.hpp"
#include "synthetic_scene.hpp"

namespace minemap::slam {
namespace {

constexpr int kPlaces = 30;

// One keyframe per place, its features attached to the place's points.
MapStore map_of_places(const RgbdCamera& camera, std::vector<test::Scene>& scenes) {
  MapStore map;
  for (int place = 0; place < kPlaces; ++place) {
    scenes.push_back(test::random_scene(500, 1000 + static_cast<std::uint32_t>(place)));
    std::vector<std::size_t> point_of_feature;
    const KeyFrameId kf =
        map.add_keyframe(test::render_frame(scenes.back(), Rigid3d(), camera, 0.0, 0,
                                            static_cast<std::uint32_t>(place), &point_of_feature),
                         Rigid3d());
    for (std::size_t f = 0; f < point_of_feature.size(); ++f) {
      const MapPointId p = map.add_map_point(scenes.back().points_world[point_of_feature[f]], kf);
      map.add_observation(p, kf, static_cast<int>(f));
      map.update_point_statistics(p);
    }
  }
  return map;
}

Frame revisit(const test::Scene& scene, const RgbdCamera& camera, std::uint32_t seed) {
  return test::render_frame(scene, test::pose_from(0.05, -0.08, 0.04, {0.1, -0.05, 0.1}), camera,
                            0.7, 10, seed);
}

TEST(Vocabulary, IsDeterministicAndMapsEveryTrainingDescriptorToAWord) {
  const test::Scene scene = test::random_scene(3000, 5);
  const Vocabulary a = Vocabulary::train(scene.descriptors);
  const Vocabulary b = Vocabulary::train(scene.descriptors);
  ASSERT_GT(a.size(), 100);
  EXPECT_LE(a.size(), 10000);
  EXPECT_EQ(a.size(), b.size());
  for (const Descriptor& d : scene.descriptors) {
    const int w = a.word(d);
    EXPECT_EQ(w, b.word(d));
    ASSERT_GE(w, 0);
    ASSERT_LT(w, a.size());
  }
  EXPECT_THROW((void)Vocabulary::train({}), InputError);
  EXPECT_THROW((void)Vocabulary::train(scene.descriptors, {1, 3, 6, 7}), InputError);
}

// An index trained on all the places of the map.
KeyframeIndex index_of(const MapStore& map) {
  KeyframeIndexConfig config;
  config.train_after_keyframes = kPlaces;
  KeyframeIndex index(config);
  index.update(map);
  return index;
}

TEST(KeyframeIndex, ARevisitedPlaceRetrievesItsKeyframeFirst) {
  const RgbdCamera camera = test::test_camera();
  std::vector<test::Scene> scenes;
  const MapStore map = map_of_places(camera, scenes);
  KeyframeIndex index = index_of(map);
  ASSERT_TRUE(index.trained());
  ASSERT_EQ(index.size(), static_cast<std::size_t>(kPlaces));
  for (int place = 0; place < kPlaces; ++place) {
    const Frame frame = revisit(scenes[static_cast<std::size_t>(place)], camera, 77);
    const std::vector<IndexMatch> matches = index.query(frame, 3);
    ASSERT_FALSE(matches.empty());
    EXPECT_EQ(matches[0].keyframe, place) << "score " << matches[0].score;
    if (matches.size() > 1) {
      EXPECT_GT(matches[0].score, 2.0 * matches[1].score);
    }
  }
  // A keyframe's own descriptors score 1 against it.
  const std::vector<IndexMatch> self = index.query(map.keyframe(4).frame, 1);
  ASSERT_EQ(self.size(), 1u);
  EXPECT_EQ(self[0].keyframe, 4);
  EXPECT_NEAR(self[0].score, 1.0, 1e-9);
}

TEST(KeyframeIndex, TrainsOnceTheMapIsLargeEnoughAndFollowsIt) {
  const RgbdCamera camera = test::test_camera();
  std::vector<test::Scene> scenes;
  const MapStore map = map_of_places(camera, scenes);
  KeyframeIndexConfig config;
  config.train_after_keyframes = kPlaces + 1;
  KeyframeIndex index(config);
  index.update(map);
  EXPECT_FALSE(index.trained());  // too few keyframes yet
  EXPECT_TRUE(index.query(map.keyframe(0).frame, 3).empty());
  config.train_after_keyframes = kPlaces;
  index = KeyframeIndex(config);
  index.update(map);
  index.erase(7);
  EXPECT_EQ(index.size(), static_cast<std::size_t>(kPlaces - 1));
  for (const IndexMatch& m : index.query(revisit(scenes[7], camera, 78), kPlaces)) {
    EXPECT_NE(m.keyframe, 7);
  }
  index.update(map);  // the map still has it
  EXPECT_EQ(index.size(), static_cast<std::size_t>(kPlaces));
  EXPECT_EQ(index.query(revisit(scenes[7], camera, 78), 1).at(0).keyframe, 7);
}

TEST(KeyframeIndex, BowScoreIsOneForEqualAndZeroForDisjointVectors) {
  const BowVector a{{1, 0.5}, {4, 0.5}}, b{{2, 0.25}, {3, 0.75}}, c{{1, 0.25}, {3, 0.75}};
  EXPECT_DOUBLE_EQ(bow_score(a, a), 1.0);
  EXPECT_DOUBLE_EQ(bow_score(a, b), 0.0);
  EXPECT_DOUBLE_EQ(bow_score(a, c), 0.25);  // 1 - (0.25 + 0.5 + 0.75) / 2
}

TEST(KeyframeIndex, RelocalizationWithTheIndexFindsTheRightKeyframe) {
  const RgbdCamera camera = test::test_camera();
  std::vector<test::Scene> scenes;
  const MapStore map = map_of_places(camera, scenes);
  KeyframeIndex index = index_of(map);
  RelocalizationConfig reloc;
  reloc.index_candidates = 5;
  const Frame frame = revisit(scenes[12], camera, 79);
  const auto candidates = relocalization_candidates(frame, map, &index, reloc);
  ASSERT_EQ(candidates.size(), 5u);  // the index's best only, not every keyframe
  EXPECT_EQ(candidates[0].keyframe, 12);
  EXPECT_EQ(relocalization_candidates(frame, map, nullptr, reloc).size(),
            static_cast<std::size_t>(kPlaces));
  const std::optional<PoseEstimate> estimate = relocalize(frame, map, camera, reloc, {}, &index);
  ASSERT_TRUE(estimate.has_value());
  EXPECT_EQ(estimate->keyframe, 12);
  EXPECT_LT(test::translation_error(estimate->camera_from_world,
                                    test::pose_from(0.05, -0.08, 0.04, {0.1, -0.05, 0.1})),
            0.01);
}

}  // namespace
}  // namespace minemap::slam
