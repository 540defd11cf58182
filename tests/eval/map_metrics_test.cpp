#include "minemap/eval/map_metrics.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace minemap::eval {
namespace {

// A floor z = 0 (rock below) scanned from 1.5 m above: free space above the floor,
// occupied voxels on it, nothing claimed inside the rock.
TEST(OccupancyScore, FloorScanIsSafeAndHasNoPhantoms) {
  occupancy::OccupancyMap map;
  std::vector<Eigen::Vector3f> floor;
  for (int i = -40; i <= 40; ++i) {
    for (int j = -40; j <= 40; ++j) floor.emplace_back(0.031f * i, 0.029f * j, 0.0f);
  }
  map.integrate_scan(floor, Eigen::Vector3d(0.01, 0.02, 1.5));
  const OccupancyScore score = score_occupancy(map, [](const Eigen::Vector3d& p) { return p.z(); });
  EXPECT_GT(score.free_voxels, 1000u);
  EXPECT_GT(score.occupied_voxels, 100u);
  EXPECT_EQ(score.free_in_solid, 0u);
  EXPECT_EQ(score.occupied_in_free_space, 0u);
}

// The same scan scored against a world whose floor really lies 0.5 m higher: the
// carved space below z = 0.5 is free space claimed inside rock.
TEST(OccupancyScore, FreeSpaceInsideRockIsCounted) {
  occupancy::OccupancyMap map;
  std::vector<Eigen::Vector3f> floor;
  for (int i = -20; i <= 20; ++i) {
    for (int j = -20; j <= 20; ++j) floor.emplace_back(0.031f * i, 0.029f * j, 0.0f);
  }
  map.integrate_scan(floor, Eigen::Vector3d(0.01, 0.02, 1.5));
  const OccupancyScore score =
      score_occupancy(map, [](const Eigen::Vector3d& p) { return p.z() - 0.5; });
  EXPECT_GT(score.free_in_solid, 100u);
  EXPECT_GT(score.free_in_solid_fraction(), 0.05);
  EXPECT_EQ(score.occupied_in_free_space, 0u);  // occupied voxels at z = 0 are inside rock
}

}  // namespace
}  // namespace minemap::eval
