#include "minemap/cloud/ray_grid.hpp"

#include <cmath>
#include <string>

#include "minemap/core/error.hpp"

namespace minemap::cloud {

RayGrid::RayGrid(const PinholeCamera& camera) : width_(camera.width), height_(camera.height) {
  camera.validate();
  rays_.resize(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_));
  for (int v = 0; v < height_; ++v) {
    for (int u = 0; u < width_; ++u) {
      const Eigen::Vector3d r = camera.ray(Eigen::Vector2d(u, v));
      rays_[static_cast<std::size_t>(v) * static_cast<std::size_t>(width_) +
            static_cast<std::size_t>(u)] = r.head<2>().cast<float>();
    }
  }
}

namespace {

void check_depth(const cv::Mat& depth_m, const RayGrid& grid) {
  if (depth_m.type() != CV_32FC1) throw InputError("depth image must be 32-bit float metres");
  if (depth_m.cols != grid.width() || depth_m.rows != grid.height()) {
    throw InputError("depth image is " + std::to_string(depth_m.cols) + "x" +
                     std::to_string(depth_m.rows) + " but the camera is " +
                     std::to_string(grid.width()) + "x" + std::to_string(grid.height()));
  }
}

template <bool kColored>
PointCloud backproject_impl(const cv::Mat& depth_m, const cv::Mat* rgb, const RayGrid& grid,
                            const BackprojectionConfig& config) {
  check_depth(depth_m, grid);
  const int stride = std::max(1, config.stride);
  PointCloud cloud;
  const std::size_t capacity = static_cast<std::size_t>((depth_m.rows + stride - 1) / stride) *
                               static_cast<std::size_t>((depth_m.cols + stride - 1) / stride);
  cloud.points.resize(capacity);
  if constexpr (kColored) cloud.colors.resize(capacity);
  std::size_t n = 0;
  for (int v = 0; v < depth_m.rows; v += stride) {
    const float* row = depth_m.ptr<float>(v);
    const cv::Vec3b* color_row = kColored ? rgb->ptr<cv::Vec3b>(v) : nullptr;
    for (int u = 0; u < depth_m.cols; u += stride) {
      const float z = row[u];
      // NaN fails both comparisons and is skipped with the invalid depths.
      if (!(z > config.min_depth_m && z <= config.max_depth_m)) continue;
      const Eigen::Vector2f& r = grid.ray(u, v);
      cloud.points[n] = Eigen::Vector3f(r.x() * z, r.y() * z, z);
      if constexpr (kColored) {
        const cv::Vec3b bgr = color_row[u];
        cloud.colors[n] = {bgr[2], bgr[1], bgr[0]};
      }
      ++n;
    }
  }
  cloud.points.resize(n);
  if constexpr (kColored) cloud.colors.resize(n);
  return cloud;
}

}  // namespace

PointCloud backproject(const cv::Mat& depth_m, const RayGrid& grid,
                       const BackprojectionConfig& config) {
  return backproject_impl<false>(depth_m, nullptr, grid, config);
}

PointCloud backproject_colored(const cv::Mat& depth_m, const cv::Mat& rgb, const RayGrid& grid,
                               const BackprojectionConfig& config) {
  if (rgb.type() != CV_8UC3 || rgb.size() != depth_m.size()) {
    throw InputError("RGB image must be 8-bit 3-channel and the size of the depth image");
  }
  return backproject_impl<true>(depth_m, &rgb, grid, config);
}

}  // namespace minemap::cloud
