#include "minemap/cloud/voxel_filter.hpp"

#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "minemap/core/error.hpp"

namespace minemap::cloud {

namespace {

// 21 bits per axis around the origin: +-1e6 voxels, 50 km at 5 cm.
std::uint64_t voxel_key(const Eigen::Vector3f& p, double inverse_size) {
  constexpr std::int64_t kOffset = 1 << 20;
  auto axis = [&](float c) {
    const std::int64_t i = static_cast<std::int64_t>(std::floor(c * inverse_size)) + kOffset;
    return static_cast<std::uint64_t>(std::clamp<std::int64_t>(i, 0, (1 << 21) - 1));
  };
  return axis(p.x()) << 42 | axis(p.y()) << 21 | axis(p.z());
}

}  // namespace

PointCloud voxel_downsample(const PointCloud& cloud, double voxel_size_m) {
  if (!(voxel_size_m > 0.0)) {
    throw InputError("voxel size " + std::to_string(voxel_size_m) + " m must be positive");
  }
  cloud.validate();
  const double inverse_size = 1.0 / voxel_size_m;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    keyed[i] = {voxel_key(cloud.points[i], inverse_size), static_cast<std::uint32_t>(i)};
  }
  tbb::parallel_sort(keyed.begin(), keyed.end());

  PointCloud out;
  for (std::size_t begin = 0; begin < keyed.size();) {
    std::size_t end = begin;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::Zero();
    Eigen::Vector3d color = Eigen::Vector3d::Zero();
    for (; end < keyed.size() && keyed[end].first == keyed[begin].first; ++end) {
      const std::uint32_t i = keyed[end].second;
      sum += cloud.points[i].cast<double>();
      if (cloud.has_colors()) {
        color += Eigen::Vector3d(cloud.colors[i].r, cloud.colors[i].g, cloud.colors[i].b);
      }
      if (cloud.has_normals()) normal += cloud.normals[i].cast<double>();
    }
    const double count = static_cast<double>(end - begin);
    out.points.push_back((sum / count).cast<float>());
    if (cloud.has_colors()) {
      const Eigen::Vector3d c = color / count;
      out.colors.push_back({static_cast<std::uint8_t>(std::lround(c.x())),
                            static_cast<std::uint8_t>(std::lround(c.y())),
                            static_cast<std::uint8_t>(std::lround(c.z()))});
    }
    if (cloud.has_normals()) {
      const double norm = normal.norm();
      out.normals.push_back(norm > 0.0 ? Eigen::Vector3f((normal / norm).cast<float>())
                                       : Eigen::Vector3f::Zero());
    }
    begin = end;
  }
  return out;
}

}  // namespace minemap::cloud
