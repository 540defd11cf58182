#include "minemap/cloud/rgb_alignment.hpp"

#include <cmath>

#include "minemap/core/error.hpp"

namespace minemap::cloud {

namespace {

// Nearest RGB pixel of a depth-frame point, or false when it leaves the image.
struct RgbProjector {
  const PinholeCamera& camera;
  Eigen::Matrix3f rotation;
  Eigen::Vector3f translation;

  bool operator()(const Eigen::Vector3f& point_depth, int& u, int& v, float& z) const {
    const Eigen::Vector3f p = rotation * point_depth + translation;
    if (p.z() <= 0.0f) return false;
    const std::optional<Eigen::Vector2d> pixel = camera.project(p.cast<double>());
    if (!pixel || !camera.contains(*pixel)) return false;
    u = static_cast<int>(std::lround(pixel->x()));
    v = static_cast<int>(std::lround(pixel->y()));
    z = p.z();
    return true;
  }
};

RgbProjector projector_of(const RgbAlignment& a) {
  return {a.rgb_camera, a.rgb_from_depth.rotation_matrix().cast<float>(),
          a.rgb_from_depth.translation().cast<float>()};
}

}  // namespace

PointCloud colorize_from_rgb(const cv::Mat& depth_m, const cv::Mat& rgb,
                             const RgbAlignment& alignment, const BackprojectionConfig& config) {
  if (rgb.type() != CV_8UC3 || rgb.cols != alignment.rgb_camera.width ||
      rgb.rows != alignment.rgb_camera.height) {
    throw InputError("RGB image must be 8-bit 3-channel of the RGB camera's size " +
                     std::to_string(alignment.rgb_camera.width) + "x" +
                     std::to_string(alignment.rgb_camera.height));
  }
  const PointCloud points = backproject(depth_m, alignment.depth_rays, config);
  const RgbProjector project = projector_of(alignment);
  PointCloud colored;
  colored.reserve(points.size(), true, false);
  int u = 0, v = 0;
  float z = 0.0f;
  for (const Eigen::Vector3f& p : points.points) {
    if (!project(p, u, v, z)) continue;
    const cv::Vec3b bgr = rgb.at<cv::Vec3b>(v, u);
    colored.points.push_back(p);
    colored.colors.push_back({bgr[2], bgr[1], bgr[0]});
  }
  return colored;
}

cv::Mat register_depth_to_rgb(const cv::Mat& depth_m, const RgbAlignment& alignment,
                              const BackprojectionConfig& config) {
  const PointCloud points = backproject(depth_m, alignment.depth_rays, config);
  const RgbProjector project = projector_of(alignment);
  cv::Mat registered(alignment.rgb_camera.height, alignment.rgb_camera.width, CV_32FC1,
                     cv::Scalar(0.0f));
  int u = 0, v = 0;
  float z = 0.0f;
  for (const Eigen::Vector3f& p : points.points) {
    if (!project(p, u, v, z)) continue;
    float& target = registered.at<float>(v, u);
    if (target == 0.0f || z < target) target = z;
  }
  return registered;
}

}  // namespace minemap::cloud
