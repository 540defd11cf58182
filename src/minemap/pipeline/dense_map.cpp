#include "minemap/pipeline/dense_map.hpp"

#include "minemap/cloud/voxel_filter.hpp"

namespace minemap::pipeline {

DenseMap::DenseMap(const PinholeCamera& camera, DenseMapConfig config)
    : rays_(camera), config_(config) {}

void DenseMap::add_keyframe(std::int64_t keyframe, double timestamp_s, const cv::Mat& depth_m,
                            const cv::Mat& rgb) {
  const PointCloud cloud = cloud::backproject_colored(depth_m, rgb, rays_, config_.backprojection);
  clouds_[keyframe] = {timestamp_s, cloud::voxel_downsample(cloud, config_.keyframe_voxel_m)};
}

PointCloud DenseMap::assemble(const KeyframePoses& poses) const {
  PointCloud world;
  for (const auto& [keyframe, stored] : clouds_) {
    if (const std::optional<Rigid3d> pose = poses(keyframe)) {
      world.append(transformed(stored.cloud, *pose));
    }
  }
  return cloud::voxel_downsample(world, config_.output_voxel_m);
}

PointCloud DenseMap::assemble_at(
    const std::function<std::optional<Rigid3d>(double timestamp_s)>& poses) const {
  PointCloud world;
  for (const auto& [keyframe, stored] : clouds_) {
    if (const std::optional<Rigid3d> pose = poses(stored.timestamp_s)) {
      world.append(transformed(stored.cloud, *pose));
    }
  }
  return cloud::voxel_downsample(world, config_.output_voxel_m);
}

std::size_t DenseMap::stored_points() const {
  std::size_t n = 0;
  for (const auto& [keyframe, stored] : clouds_) n += stored.cloud.size();
  return n;
}

}  // namespace minemap::pipeline
