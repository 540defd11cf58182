#include "minemap/occupancy/occupancy_map.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "minemap/core/error.hpp"
#include "minemap/occupancy/map_file.hpp"
#include "scenes.hpp"

namespace minemap::occupancy {
namespace {

const Eigen::AlignedBox3d kRoom(Eigen::Vector3d(-1.0, -1.5, -1.2), Eigen::Vector3d(3.0, 1.5, 1.3));

OccupancyMap room_map(OccupancyConfig config = {}) {
  OccupancyMap map(config);
  const cloud::RayGrid rays(test::small_camera());
  for (double yaw : {0.0, 0.8, -0.8, 2.5}) {
    const Rigid3d pose = test::looking_along_x({0.5, 0.1, 0.05}, yaw);
    map.integrate_depth(test::render_box_depth(kRoom, rays, pose), rays, pose);
  }
  return map;
}

TEST(OccupancyConfig, DefaultsAreOctomapsAndBadValuesAreNamed) {
  const OccupancyConfig c;
  EXPECT_EQ(c.prob_hit, 0.7);
  EXPECT_EQ(c.prob_miss, 0.4);
  EXPECT_EQ(c.clamp_min, 0.1192);
  EXPECT_EQ(c.clamp_max, 0.971);
  EXPECT_EQ(c.occupied_threshold, 0.5);
  OccupancyConfig bad;
  bad.resolution_m = 0.0;
  EXPECT_THROW(OccupancyMap{bad}, InputError);
  bad = {};
  bad.free_threshold = 0.8;
  bad.occupied_threshold = 0.6;
  try {
    OccupancyMap map(bad);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("free_threshold"), std::string::npos) << e.what();
  }
  bad = {};
  bad.prob_hit = 0.4;
  EXPECT_THROW(OccupancyMap{bad}, InputError);
}

TEST(Integration, BoxRoomIsOccupiedAtTheWallsFreeInsideUnknownBehind) {
  OccupancyConfig config;
  config.max_range_m = 0.0;  // the room is small: no range limit
  const OccupancyMap map = room_map(config);
  const cloud::RayGrid rays(test::small_camera());
  const Rigid3d pose = test::looking_along_x({0.5, 0.1, 0.05}, 0.0);
  const cv::Mat depth = test::render_box_depth(kRoom, rays, pose);
  int checked = 0;
  for (int v = 2; v < rays.height() - 2; v += 3) {
    for (int u = 2; u < rays.width() - 2; u += 3) {
      const Eigen::Vector2f& r = rays.ray(u, v);
      const double z = depth.at<float>(v, u);
      const Eigen::Vector3d direction = pose.rotation_matrix() * Eigen::Vector3d(r.x(), r.y(), 1.0);
      const Eigen::Vector3d wall = pose.translation() + direction * z;
      const Eigen::Vector3d unit = direction.normalized();
      // The wall point lies on a voxel face; rounding may put it on either side.
      EXPECT_TRUE(map.state(Eigen::Vector3d(wall - unit * 1e-4)) == VoxelState::kOccupied ||
                  map.state(Eigen::Vector3d(wall + unit * 1e-4)) == VoxelState::kOccupied)
          << wall.transpose();
      EXPECT_EQ(map.state(Eigen::Vector3d(pose.translation() + direction * (0.5 * z))),
                VoxelState::kFree);
      const Eigen::Vector3d behind = wall + unit * 0.3;
      if (kRoom.exteriorDistance(behind) > 0.1) {
        EXPECT_EQ(map.state(behind), VoxelState::kUnknown) << behind.transpose();
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 400);
  // No voxel outside the room (beyond one voxel of the walls) was ever touched.
  for (const Leaf& leaf : map.leaves()) {
    const Eigen::Vector3d c = leaf.center(map.resolution());
    EXPECT_TRUE(kRoom.exteriorDistance(c) <= 0.2) << c.transpose();
  }
}

TEST(Integration, EachVoxelIsUpdatedOncePerScanAndOccupiedWins) {
  OccupancyMap map;
  const Eigen::Vector3d origin(0.01, 0.01, 0.01);
  // Ten rays end in one voxel; another ray passes through that voxel to a farther end.
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 10; ++i) points.emplace_back(1.0f + 0.001f * i, 0.01f, 0.01f);
  points.emplace_back(2.0f, 0.012f, 0.01f);
  const IntegrationStats stats = map.integrate_scan(points, origin);
  EXPECT_EQ(stats.rays, 11u);
  const LogOddsModel& m = map.model();
  EXPECT_EQ(map.log_odds(map.key({1.005, 0.01, 0.01})), m.hit);  // once, not ten times
  EXPECT_EQ(map.log_odds(map.key({2.0, 0.01, 0.01})), m.hit);
  EXPECT_EQ(map.log_odds(map.key({0.5, 0.01, 0.01})), m.miss);  // passed by 11 rays, updated once
  EXPECT_EQ(map.log_odds(map.key(origin)), m.miss);             // the sensor's own voxel is free
  EXPECT_EQ(stats.voxels_hit, 2u);
  EXPECT_EQ(stats.voxels_missed, 39u);  // voxels 0..39 along x, except the hit at 20
}

TEST(Integration, RayBundleWithItsOwnOriginsIsOneScan) {
  OccupancyMap map;
  // Two sensors whose rays cross: the crossing voxel is free (passed by both, updated
  // once); each end is occupied, even where the other ray passes it.
  const std::vector<Ray> rays{{{0.01, 0.01, 0.01}, {1.01, 0.01, 0.01}},
                              {{0.51, -0.49, 0.01}, {0.51, 0.51, 0.01}},
                              {{1.01, -0.49, 0.01}, {1.01, 0.51, 0.01}}};
  const IntegrationStats stats = map.integrate_rays(rays);
  EXPECT_EQ(stats.rays, 3u);
  EXPECT_EQ(map.log_odds(map.key({0.51, 0.01, 0.01})), map.model().miss);
  EXPECT_EQ(map.log_odds(map.key({1.01, 0.01, 0.01})), map.model().hit);
  EXPECT_EQ(map.log_odds(map.key({0.51, 0.51, 0.01})), map.model().hit);
  EXPECT_EQ(map.state(Eigen::Vector3d(0.51, -0.45, 0.01)), VoxelState::kFree);
}

TEST(Integration, RaysBeyondMaxRangeOnlyCarveFreeSpaceUpToTheRange) {
  OccupancyConfig config;
  config.max_range_m = 1.0;
  OccupancyMap map(config);
  const std::vector<Eigen::Vector3f> points{{3.0f, 0.01f, 0.01f}};
  const IntegrationStats stats = map.integrate_scan(points, Eigen::Vector3d(0.01, 0.01, 0.01));
  EXPECT_EQ(stats.rays_beyond_range, 1u);
  EXPECT_EQ(stats.voxels_hit, 0u);
  EXPECT_EQ(map.state(Eigen::Vector3d(0.9, 0.01, 0.01)), VoxelState::kFree);
  EXPECT_EQ(map.state(Eigen::Vector3d(1.2, 0.01, 0.01)), VoxelState::kUnknown);
  EXPECT_EQ(map.state(Eigen::Vector3d(3.0, 0.01, 0.01)), VoxelState::kUnknown);
}

TEST(Integration, ZeroLengthRayMarksOnlyItsVoxelOccupied) {
  OccupancyMap map;
  const std::vector<Eigen::Vector3f> points{{0.3f, 0.3f, 0.3f}};
  const IntegrationStats stats = map.integrate_scan(points, Eigen::Vector3d(0.3, 0.3, 0.3));
  EXPECT_EQ(stats.voxels_hit, 1u);
  EXPECT_EQ(stats.voxels_missed, 0u);
  EXPECT_EQ(map.state(Eigen::Vector3d(0.3, 0.3, 0.3)), VoxelState::kOccupied);
}

TEST(Integration, NonFiniteAndOutOfRangePointsAreRejected) {
  OccupancyMap map;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Eigen::Vector3f> points{
      {nan, 0.0f, 0.0f}, {1e9f, 0.0f, 0.0f}, {0.5f, 0.0f, 0.0f}};
  OccupancyConfig unlimited;
  unlimited.max_range_m = 0.0;
  OccupancyMap far(unlimited);
  const IntegrationStats stats = far.integrate_scan(points, Eigen::Vector3d::Zero());
  EXPECT_EQ(stats.rays_rejected, 2u);
  EXPECT_EQ(stats.rays, 1u);
  EXPECT_EQ(far.state(Eigen::Vector3d(0.5, 0.0, 0.0)), VoxelState::kOccupied);
}

TEST(LogOdds, ClampingAndThreeStateThresholds) {
  OccupancyConfig config;
  config.free_threshold = 0.3;
  config.occupied_threshold = 0.7;
  OccupancyMap map(config);
  const LogOddsModel& m = map.model();
  const std::vector<Eigen::Vector3f> end{{0.52f, 0.01f, 0.01f}};
  const Eigen::Vector3d origin(0.01, 0.01, 0.01);
  const Eigen::Vector3d wall(0.52, 0.01, 0.01), path(0.26, 0.01, 0.01);
  map.integrate_scan(end, origin);
  EXPECT_EQ(map.state(wall), VoxelState::kOccupied);  // p = 0.7 exactly: occupied (>=)
  EXPECT_EQ(map.state(path), VoxelState::kUnknown);   // p = 0.4: between the thresholds
  map.integrate_scan(end, origin);
  EXPECT_EQ(map.state(path), VoxelState::kUnknown);  // two misses: p = 0.308
  map.integrate_scan(end, origin);
  EXPECT_EQ(map.state(path), VoxelState::kFree);  // three misses: p = 0.229
  for (int i = 0; i < 20; ++i) map.integrate_scan(end, origin);
  EXPECT_EQ(map.log_odds(map.key(wall)), m.max);  // clamped at 0.971
  EXPECT_EQ(map.log_odds(map.key(path)), m.min);  // clamped at 0.1192
  EXPECT_NEAR(*map.probability(wall), 0.971, 1e-6);
  // A hit on a clamped free voxel adds to the clamped value.
  const std::vector<Eigen::Vector3f> to_path{{0.26f, 0.01f, 0.01f}};
  map.integrate_scan(to_path, origin);
  EXPECT_EQ(map.log_odds(map.key(path)), m.min + m.hit);
}

TEST(Integration, DeterministicWithAnyNumberOfThreads) {
  std::vector<unsigned char> serial, parallel;
  {
    const tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    serial = encode_map(room_map());
  }
  parallel = encode_map(room_map());
  EXPECT_EQ(serial, parallel);
}

TEST(Integration, NoBoundingBoxATwoKilometreRoadwayFits) {
  OccupancyMap map;
  const std::vector<Eigen::Vector3f> points{{0.5f, 0.0f, 0.0f}};
  for (double x : {-2000.0, 0.0, 2000.0, 100000.0}) {
    std::vector<Eigen::Vector3f> shifted{points[0] +
                                         Eigen::Vector3f(static_cast<float>(x), 0.0f, 0.0f)};
    map.integrate_scan(shifted, Eigen::Vector3d(x, 0.0, 0.0));
    EXPECT_EQ(map.state(Eigen::Vector3d(x + 0.5, 0.0, 0.0)), VoxelState::kOccupied);
    EXPECT_EQ(map.state(Eigen::Vector3d(x + 0.2, 0.0, 0.0)), VoxelState::kFree);
  }
  EXPECT_LT(map.memory_bytes(), 2'000'000u);  // one 1 MiB chunk of dense children, small index
}

TEST(Integration, ScansTooLargeForTheDenseGridAreMarkedSparselyAlike) {
  OccupancyConfig unlimited;
  unlimited.max_range_m = 0.0;
  OccupancyMap together(unlimited), apart(unlimited);
  const Eigen::Vector3d origin(0.01, 0.01, 0.01);
  const std::vector<Eigen::Vector3f> a{{300.0f, 0.01f, 0.01f}}, b{{0.01f, 300.0f, 0.01f}};
  const std::vector<Eigen::Vector3f> both{a[0], b[0]};
  together.integrate_scan(both, origin);  // a 6000 x 6000 voxel box: the sparse path
  apart.integrate_scan(a, origin);        // thin boxes: the dense path
  apart.integrate_scan(b, origin);
  std::size_t known = 0;
  apart.for_each_known_voxel([&](const VoxelKey& k, float) {
    ASSERT_EQ(together.state(k), apart.state(k));
    ++known;
  });
  EXPECT_EQ(known, 2u * 6000u + 1u);  // 2 x 6000 free sharing the origin voxel, 2 hits
  EXPECT_EQ(together.state(Eigen::Vector3d(300.0, 0.01, 0.01)), VoxelState::kOccupied);
}

TEST(Changes, ReportExactlyTheVoxelsWhoseStateChanged) {
  OccupancyConfig config;
  config.track_changes = true;
  config.free_threshold = 0.3;
  config.occupied_threshold = 0.7;
  OccupancyMap map(config);
  const std::vector<Eigen::Vector3f> a{{1.0f, 0.01f, 0.01f}}, b{{0.6f, 0.3f, 0.01f}};
  const Eigen::Vector3d origin(0.01, 0.01, 0.01);
  // Every voxel the map knows, with its state.
  const auto snapshot = [&] {
    std::map<VoxelKey, VoxelState> s;
    map.for_each_known_voxel([&](const VoxelKey& k, float v) { s[k] = map.model().classify(v); });
    return s;
  };
  for (const auto* scan : {&a, &a, &b, &a}) {
    const auto before = snapshot();
    map.integrate_scan(*scan, origin);
    const auto after = snapshot();
    std::vector<VoxelKey> expected;
    for (const auto& [k, s] : after) {
      const auto it = before.find(k);
      if ((it == before.end() ? VoxelState::kUnknown : it->second) != s) expected.push_back(k);
    }
    EXPECT_EQ(map.take_changes(), expected);
  }
  EXPECT_TRUE(map.take_changes().empty());
}

// Replacing a block (as the pose-following map re-places a region) records the voxels whose
// state the new values change, and only those.
TEST(Changes, ReplacingABlockReportsTheVoxelsWhoseStateChanged) {
  OccupancyConfig config;
  config.track_changes = true;
  OccupancyMap map(config);
  const std::vector<Eigen::Vector3f> scan{{1.0f, 0.01f, 0.01f}, {0.2f, 0.3f, 0.01f}};
  map.integrate_scan(scan, Eigen::Vector3d(0.01, 0.01, 0.01));
  (void)map.take_changes();
  OccupancyMap other;  // the same block of another map: one voxel free there, the rest unknown
  other.set_log_odds({1, 2, 3}, other.model().min);
  const std::optional<occupancy::BlockData> replacement = other.find_block_data({0, 0, 0});
  ASSERT_TRUE(replacement.has_value());
  std::map<VoxelKey, VoxelState> before;
  for (int z = 0; z < 8; ++z) {
    for (int y = 0; y < 8; ++y) {
      for (int x = 0; x < 8; ++x) before[{x, y, z}] = map.state(VoxelKey{x, y, z});
    }
  }
  map.set_block(*replacement);
  std::vector<VoxelKey> expected;
  for (const auto& [k, s] : before) {
    if (map.state(k) != s) expected.push_back(k);
  }
  EXPECT_FALSE(expected.empty());
  EXPECT_EQ(map.take_changes(), expected);
  map.set_block(*replacement);  // the same values again: nothing changes
  EXPECT_TRUE(map.take_changes().empty());
}

}  // namespace
}  // namespace minemap::occupancy
