#include "minemap/geometry/camera.hpp"

#include <Eigen/LU>
#include <cmath>
#include <string>

#include "minemap/core/error.hpp"

namespace minemap {

Eigen::Vector2d PinholeCamera::distort(const Eigen::Vector2d& n) const {
  const Distortion& d = distortion;
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {x * radial + 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x),
          y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y};
}

Eigen::Matrix2d PinholeCamera::distortion_jacobian(const Eigen::Vector2d& n) const {
  const Distortion& d = distortion;
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  const double dradial_dr2 = d.k1 + r2 * (2.0 * d.k2 + 3.0 * r2 * d.k3);
  Eigen::Matrix2d j;
  j(0, 0) = radial + 2.0 * x * x * dradial_dr2 + 2.0 * d.p1 * y + 6.0 * d.p2 * x;
  j(0, 1) = 2.0 * x * y * dradial_dr2 + 2.0 * d.p1 * x + 2.0 * d.p2 * y;
  j(1, 0) = 2.0 * x * y * dradial_dr2 + 2.0 * d.p1 * x + 2.0 * d.p2 * y;
  j(1, 1) = radial + 2.0 * y * y * dradial_dr2 + 6.0 * d.p1 * y + 2.0 * d.p2 * x;
  return j;
}

Eigen::Vector2d PinholeCamera::undistort(const Eigen::Vector2d& distorted) const {
  if (distortion.is_zero()) return distorted;
  Eigen::Vector2d n = distorted;
  for (int iteration = 0; iteration < 30; ++iteration) {
    const Eigen::Vector2d residual = distort(n) - distorted;
    if (residual.squaredNorm() < 1e-24) break;
    n -= distortion_jacobian(n).inverse() * residual;
  }
  return n;
}

std::optional<Eigen::Vector2d> PinholeCamera::project(const Eigen::Vector3d& p) const {
  if (p.z() <= 0.0) return std::nullopt;
  const Eigen::Vector2d n = distort(Eigen::Vector2d(p.x() / p.z(), p.y() / p.z()));
  return Eigen::Vector2d(fx * n.x() + cx, fy * n.y() + cy);
}

Eigen::Vector3d PinholeCamera::ray(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d n =
      undistort(Eigen::Vector2d((pixel.x() - cx) / fx, (pixel.y() - cy) / fy));
  return {n.x(), n.y(), 1.0};
}

Eigen::Vector3d PinholeCamera::unproject(const Eigen::Vector2d& pixel, double depth_m) const {
  return ray(pixel) * depth_m;
}

bool PinholeCamera::contains(const Eigen::Vector2d& pixel) const {
  return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < width - 0.5 &&
         pixel.y() < height - 0.5;
}

Eigen::Matrix3d PinholeCamera::intrinsic_matrix() const {
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
  k(0, 0) = fx;
  k(1, 1) = fy;
  k(0, 2) = cx;
  k(1, 2) = cy;
  return k;
}

void PinholeCamera::validate() const {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw InputError("camera: " + what);
  };
  require(width > 0 && height > 0, "image size " + std::to_string(width) + "x" +
                                       std::to_string(height) + " is not positive");
  require(std::isfinite(fx) && fx > 0.0, "fx " + std::to_string(fx) + " is not positive");
  require(std::isfinite(fy) && fy > 0.0, "fy " + std::to_string(fy) + " is not positive");
  require(std::isfinite(cx) && std::isfinite(cy), "cx or cy is not finite");
  const Distortion& d = distortion;
  require(std::isfinite(d.k1) && std::isfinite(d.k2) && std::isfinite(d.p1) &&
              std::isfinite(d.p2) && std::isfinite(d.k3),
          "distortion coefficient is not finite");
}

}  // namespace minemap
