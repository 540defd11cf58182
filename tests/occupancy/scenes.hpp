#pragma once
// Analytic scenes for the occupancy tests: depth images of the inside of an axis-aligned
// box (a room, or a long box tunnel) rendered exactly from a known pose.

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>

#include "minemap/cloud/ray_grid.hpp"
#include "minemap/geometry/camera.hpp"
#include "minemap/geometry/rigid3.hpp"

namespace minemap::test {

inline PinholeCamera small_camera(int width = 80, int height = 60) {
  const double f = 0.8 * width;
  return {width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0, {}};
}

// Distance along direction (any length) from origin, inside the box, to its wall.
inline double distance_to_wall(const Eigen::AlignedBox3d& box, const Eigen::Vector3d& origin,
                               const Eigen::Vector3d& direction) {
  double t = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    if (direction[i] > 0) t = std::min(t, (box.max()[i] - origin[i]) / direction[i]);
    if (direction[i] < 0) t = std::min(t, (box.min()[i] - origin[i]) / direction[i]);
  }
  return t;
}

// Depth (z in the camera frame) of the box's walls seen from inside it.
inline cv::Mat render_box_depth(const Eigen::AlignedBox3d& box, const cloud::RayGrid& rays,
                                const Rigid3d& world_from_camera) {
  cv::Mat depth(rays.height(), rays.width(), CV_32FC1);
  const Eigen::Matrix3d rotation = world_from_camera.rotation_matrix();
  for (int v = 0; v < rays.height(); ++v) {
    for (int u = 0; u < rays.width(); ++u) {
      const Eigen::Vector2f& r = rays.ray(u, v);
      const Eigen::Vector3d direction_world = rotation * Eigen::Vector3d(r.x(), r.y(), 1.0);
      depth.at<float>(v, u) = static_cast<float>(
          distance_to_wall(box, world_from_camera.translation(), direction_world));
    }
  }
  return depth;
}

// A camera at position looking along +x with y down and z forward mapped to world x.
inline Rigid3d looking_along_x(const Eigen::Vector3d& position, double yaw_rad = 0.0) {
  Eigen::Matrix3d world_from_camera;
  world_from_camera << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const Eigen::Matrix3d yaw =
      Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return Rigid3d(Eigen::Quaterniond(yaw * world_from_camera), position);
}

}  // namespace minemap::test
