// Back-projection of a 640x480 depth frame through the ray grid (seed
// Algorithm 1). Target: <= 1 ms per frame.

#include <benchmark/benchmark.h>

#include <random>

#include "minemap/cloud/ray_grid.hpp"
#include "minemap/cloud/voxel_filter.hpp"
#include "minemap/io/camera_config.hpp"

namespace {

cv::Mat roadway_like_depth() {
  cv::Mat depth(480, 640, CV_32FC1);
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(0.3f, 8.0f);
  std::uniform_real_distribution<float> hole(0.0f, 1.0f);
  for (int v = 0; v < depth.rows; ++v) {
    for (int c = 0; c < depth.cols; ++c) depth.at<float>(v, c) = hole(rng) < 0.1f ? 0.0f : u(rng);
  }
  return depth;
}

void BM_Backproject640x480(benchmark::State& state) {
  const minemap::cloud::RayGrid grid(minemap::io::tum_freiburg1_rig().depth_camera);
  const cv::Mat depth = roadway_like_depth();
  for (auto _ : state) {
    minemap::PointCloud cloud = minemap::cloud::backproject(depth, grid);
    benchmark::DoNotOptimize(cloud.points.data());
  }
  state.SetItemsProcessed(state.iterations() * depth.rows * depth.cols);
}
BENCHMARK(BM_Backproject640x480)->Unit(benchmark::kMillisecond);

void BM_RayGridPrecompute(benchmark::State& state) {
  const minemap::PinholeCamera camera = minemap::io::tum_freiburg1_rig().depth_camera;
  for (auto _ : state) benchmark::DoNotOptimize(minemap::cloud::RayGrid(camera));
}
BENCHMARK(BM_RayGridPrecompute)->Unit(benchmark::kMillisecond);

void BM_VoxelDownsampleFrame(benchmark::State& state) {
  const minemap::cloud::RayGrid grid(minemap::io::tum_freiburg1_rig().depth_camera);
  const minemap::PointCloud cloud = minemap::cloud::backproject(roadway_like_depth(), grid);
  for (auto _ : state) benchmark::DoNotOptimize(minemap::cloud::voxel_downsample(cloud, 0.05));
}
BENCHMARK(BM_VoxelDownsampleFrame)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
