#include <gtest/gtest.h>

#include <random>

#include "minemap/cloud/nearest_neighbors.hpp"
#include "minemap/cloud/outlier_filter.hpp"
#include "minemap/cloud/voxel_filter.hpp"
#include "minemap/core/error.hpp"

namespace minemap::cloud {
namespace {

TEST(VoxelFilter, CentroidAndMeanColourPerVoxel) {
  PointCloud cloud;
  cloud.points = {
      {0.01f, 0.01f, 0.01f}, {0.03f, 0.03f, 0.03f}, {0.11f, 0.01f, 0.01f}, {-0.01f, 0.0f, 0.0f}};
  cloud.colors = {{0, 0, 0}, {100, 200, 50}, {7, 7, 7}, {1, 2, 3}};
  const PointCloud out = voxel_downsample(cloud, 0.05);
  ASSERT_EQ(out.size(), 3u);  // (-1,0,0), (0,0,0) and (2,0,0)
  bool found = false;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if ((out.points[i] - Eigen::Vector3f(0.02f, 0.02f, 0.02f)).norm() < 1e-6f) {
      found = true;
      EXPECT_EQ(out.colors[i], (Rgb8{50, 100, 25}));
    }
  }
  EXPECT_TRUE(found);
  EXPECT_THROW((void)voxel_downsample(cloud, 0.0), InputError);
}

TEST(VoxelFilter, DensePlaneKeepsOnePointPerCell) {
  PointCloud cloud;
  for (int i = 0; i < 200; ++i) {
    for (int j = 0; j < 200; ++j)
      cloud.points.emplace_back(i * 0.005f + 0.0025f, j * 0.005f + 0.0025f, 1.0f);
  }
  EXPECT_EQ(voxel_downsample(cloud, 0.1).size(), 100u);  // 1 m x 1 m at 0.1 m
}

TEST(OutlierFilter, RemovesIsolatedPointsFromAPlane) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PointCloud cloud;
  for (int i = 0; i < 5000; ++i) cloud.points.emplace_back(u(rng), u(rng), 0.0f);
  for (int i = 0; i < 20; ++i) cloud.points.emplace_back(u(rng), u(rng), 0.5f + u(rng));
  const PointCloud kept = remove_statistical_outliers(cloud, {20, 2.0});
  std::size_t outliers_left = 0;
  for (const auto& p : kept.points) outliers_left += p.z() > 0.25f;
  EXPECT_EQ(outliers_left, 0u);
  EXPECT_GT(kept.size(), 4700u);
}

TEST(NearestNeighbors, MatchesBruteForce) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<Eigen::Vector3f> points(2000);
  for (auto& p : points) p = {u(rng), u(rng), u(rng)};
  const NearestNeighbors index(points);
  for (int q = 0; q < 50; ++q) {
    const Eigen::Vector3f query(u(rng), u(rng), u(rng));
    float best = 1e9f;
    for (const auto& p : points) best = std::min(best, (p - query).norm());
    EXPECT_NEAR(index.nearest_distance(query), best, 1e-6f);
    const auto five = index.nearest(query, 5);
    ASSERT_EQ(five.size(), 5u);
    EXPECT_NEAR(five[0].distance_m, best, 1e-6f);
    for (std::size_t i = 1; i < five.size(); ++i)
      EXPECT_LE(five[i - 1].distance_m, five[i].distance_m);
  }
}

}  // namespace
}  // namespace minemap::cloud
