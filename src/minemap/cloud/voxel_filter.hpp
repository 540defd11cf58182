#pragma once
// Voxel-grid downsampling: one point per occupied voxel at the centroid of its
// points, with averaged colour and normal.

#include "minemap/geometry/point_cloud.hpp"

namespace minemap::cloud {

// Output order is by voxel index (deterministic). Throws InputError unless
// voxel_size_m > 0.
[[nodiscard]] PointCloud voxel_downsample(const PointCloud& cloud, double voxel_size_m);

}  // namespace minemap::cloud
