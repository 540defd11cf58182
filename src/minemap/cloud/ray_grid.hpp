#pragma once
// Seed Algorithm 1: a depth image becomes a point cloud by multiplying each valid
// depth with its pixel's precomputed, undistorted ray (x/z, y/z, 1).

#include <limits>
#include <opencv2/core.hpp>
#include <vector>

#include "minemap/geometry/camera.hpp"
#include "minemap/geometry/point_cloud.hpp"

namespace minemap::cloud {

// Per-pixel normalized rays of one camera, computed once (undistortion included).
class RayGrid {
 public:
  explicit RayGrid(const PinholeCamera& camera);
  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  // (x/z, y/z) of pixel (u, v).
  [[nodiscard]] const Eigen::Vector2f& ray(int u, int v) const {
    return rays_[static_cast<std::size_t>(v) * static_cast<std::size_t>(width_) +
                 static_cast<std::size_t>(u)];
  }

 private:
  int width_ = 0, height_ = 0;
  std::vector<Eigen::Vector2f> rays_;
};

struct BackprojectionConfig {
  float min_depth_m = 0.0f;  // depths <= this are invalid (0 marks "no return")
  float max_depth_m = std::numeric_limits<float>::infinity();
  int stride = 1;  // use every stride-th pixel in u and v
};

// Points in the depth camera's frame. Throws InputError if the image is not
// CV_32FC1 of the grid's size.
[[nodiscard]] PointCloud backproject(const cv::Mat& depth_m, const RayGrid& grid,
                                     const BackprojectionConfig& config = {});

// As backproject, colouring each point from an RGB image registered to the depth
// image (same size, CV_8UC3 BGR).
[[nodiscard]] PointCloud backproject_colored(const cv::Mat& depth_m, const cv::Mat& rgb,
                                             const RayGrid& grid,
                                             const BackprojectionConfig& config = {});

}  // namespace minemap::cloud
