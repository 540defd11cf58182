#pragma once
// Seed Algorithm 2: colour a depth camera's points from a separate RGB camera
// through the extrinsic rgb_from_depth and the RGB intrinsics; points that fall
// outside the RGB image (or behind it) are dropped.

#include <opencv2/core.hpp>

#include "minemap/cloud/ray_grid.hpp"
#include "minemap/geometry/camera.hpp"
#include "minemap/geometry/point_cloud.hpp"
#include "minemap/geometry/rigid3.hpp"

namespace minemap::cloud {

struct RgbAlignment {
  RayGrid depth_rays;        // of the depth camera
  PinholeCamera rgb_camera;  // intrinsics and distortion of the RGB image
  Rigid3d rgb_from_depth;
};

// Coloured points in the depth camera's frame. rgb is CV_8UC3 BGR of the RGB
// camera's size; colours are sampled at the nearest pixel.
[[nodiscard]] PointCloud colorize_from_rgb(const cv::Mat& depth_m, const cv::Mat& rgb,
                                           const RgbAlignment& alignment,
                                           const BackprojectionConfig& config = {});

// The depth image re-rendered in the RGB camera (CV_32FC1 of the RGB size), the
// nearest surface winning where several depth pixels land on one RGB pixel.
[[nodiscard]] cv::Mat register_depth_to_rgb(const cv::Mat& depth_m, const RgbAlignment& alignment,
                                            const BackprojectionConfig& config = {});

}  // namespace minemap::cloud
