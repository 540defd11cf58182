#pragma once
// Pinhole camera with Brown-Conrady distortion (OpenCV's k1 k2 p1 p2 k3 model).

#include <Eigen/Core>
#include <optional>

namespace minemap {

struct Distortion {
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;
  [[nodiscard]] bool is_zero() const {
    return k1 == 0.0 && k2 == 0.0 && p1 == 0.0 && p2 == 0.0 && k3 == 0.0;
  }
};

struct PinholeCamera {
  int width = 0;
  int height = 0;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  Distortion distortion;

  // Undistorted normalized coordinates (x/z, y/z) to distorted ones.
  [[nodiscard]] Eigen::Vector2d distort(const Eigen::Vector2d& normalized) const;
  // d distort / d normalized, for Gauss-Newton inversion and tests.
  [[nodiscard]] Eigen::Matrix2d distortion_jacobian(const Eigen::Vector2d& normalized) const;
  // Inverse of distort() by Gauss-Newton; exact to ~1e-12 inside the image.
  [[nodiscard]] Eigen::Vector2d undistort(const Eigen::Vector2d& distorted) const;

  // Pixel of a point in the camera frame (z forward); nullopt behind the camera.
  [[nodiscard]] std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& point_camera) const;
  // Point in the camera frame with the given z that images at the pixel.
  [[nodiscard]] Eigen::Vector3d unproject(const Eigen::Vector2d& pixel, double depth_m) const;
  // Undistorted normalized ray (x, y, 1) through a pixel.
  [[nodiscard]] Eigen::Vector3d ray(const Eigen::Vector2d& pixel) const;
  // Pixel centre (u, v) lies inside [-0.5, width-0.5) x [-0.5, height-0.5).
  [[nodiscard]] bool contains(const Eigen::Vector2d& pixel) const;
  [[nodiscard]] Eigen::Matrix3d intrinsic_matrix() const;
  // Throws InputError naming the bad field.
  void validate() const;
};

}  // namespace minemap
