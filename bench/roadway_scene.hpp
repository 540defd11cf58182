#pragma once
// A mine roadway for the occupancy benchmarks: an endless arched tunnel along +x (flat
// floor at z = 0, vertical walls at y = +-2.5 m up to 3 m, a semicircular roof), rendered
// exactly into depth images. Local to bench/ so that the benchmarks need no simulator.

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>

#include "minemap/cloud/ray_grid.hpp"
#include "minemap/geometry/rigid3.hpp"

namespace minemap::bench {

struct ArchedTunnel {
  double half_width_m = 2.5;
  double wall_height_m = 3.0;

  // Distance along direction (any length) from an inside origin to the tunnel surface.
  [[nodiscard]] double distance(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    double t = std::numeric_limits<double>::infinity();
    if (d.z() < 0.0) t = std::min(t, -o.z() / d.z());
    if (d.y() != 0.0) {
      const double tw = ((d.y() > 0.0 ? half_width_m : -half_width_m) - o.y()) / d.y();
      if (o.z() + tw * d.z() <= wall_height_m) t = std::min(t, tw);
    }
    // Roof: y^2 + (z - wall_height)^2 = half_width^2, the exit root from inside.
    const double a = d.y() * d.y() + d.z() * d.z();
    if (a > 0.0) {
      const double oz = o.z() - wall_height_m;
      const double b = o.y() * d.y() + oz * d.z();
      const double c = o.y() * o.y() + oz * oz - half_width_m * half_width_m;
      const double tr = (-b + std::sqrt(b * b - a * c)) / a;
      if (o.z() + tr * d.z() >= wall_height_m) t = std::min(t, tr);
    }
    return t;
  }
};

// 640x480 with a 62 x 49 degree field of view, like the seed's depth camera class.
inline PinholeCamera roadway_camera() { return {640, 480, 525.0, 525.0, 319.5, 239.5, {}}; }

// The camera at distance x_m along the roadway, 1.6 m high, looking along it, pitched
// 10 degrees down and yawed slightly so that frames differ.
inline Rigid3d roadway_pose(double x_m) {
  Eigen::Matrix3d base;  // camera z to world x, camera x to -y, camera y to -z
  base << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const double yaw = 0.15 * std::sin(0.37 * x_m);
  const Eigen::Matrix3d turn = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(10.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()))
                                   .toRotationMatrix();
  return Rigid3d(Eigen::Quaterniond(turn * base),
                 Eigen::Vector3d(x_m, 0.4 * std::sin(0.21 * x_m), 1.6));
}

// Depth (z in the camera frame, metres) of the tunnel seen from the pose.
inline cv::Mat render_roadway_depth(const ArchedTunnel& tunnel, const cloud::RayGrid& rays,
                                    const Rigid3d& world_from_camera) {
  cv::Mat depth(rays.height(), rays.width(), CV_32FC1);
  const Eigen::Matrix3d rotation = world_from_camera.rotation_matrix();
  for (int v = 0; v < rays.height(); ++v) {
    float* row = depth.ptr<float>(v);
    for (int u = 0; u < rays.width(); ++u) {
      const Eigen::Vector2f& r = rays.ray(u, v);
      row[u] = static_cast<float>(tunnel.distance(world_from_camera.translation(),
                                                  rotation * Eigen::Vector3d(r.x(), r.y(), 1.0)));
    }
  }
  return depth;
}

}  // namespace minemap::bench
