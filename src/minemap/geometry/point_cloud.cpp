#include "minemap/geometry/point_cloud.hpp"

#include <string>

#include "minemap/core/error.hpp"

namespace minemap {

void PointCloud::reserve(std::size_t n, bool with_colors, bool with_normals) {
  points.reserve(n);
  if (with_colors) colors.reserve(n);
  if (with_normals) normals.reserve(n);
}

void PointCloud::append(const PointCloud& other) {
  if (!empty() && (has_colors() != other.has_colors() || has_normals() != other.has_normals())) {
    throw InputError("point cloud: cannot append a cloud with different attributes");
  }
  points.insert(points.end(), other.points.begin(), other.points.end());
  colors.insert(colors.end(), other.colors.begin(), other.colors.end());
  normals.insert(normals.end(), other.normals.begin(), other.normals.end());
}

void PointCloud::validate() const {
  if (has_colors() && colors.size() != points.size()) {
    throw InputError("point cloud: " + std::to_string(colors.size()) + " colours for " +
                     std::to_string(points.size()) + " points");
  }
  if (has_normals() && normals.size() != points.size()) {
    throw InputError("point cloud: " + std::to_string(normals.size()) + " normals for " +
                     std::to_string(points.size()) + " points");
  }
}

PointCloud transformed(const PointCloud& cloud_a, const Rigid3d& b_from_a) {
  PointCloud cloud_b = cloud_a;
  const Eigen::Matrix3f rotation = b_from_a.rotation_matrix().cast<float>();
  const Eigen::Vector3f translation = b_from_a.translation().cast<float>();
  for (Eigen::Vector3f& p : cloud_b.points) p = rotation * p + translation;
  for (Eigen::Vector3f& n : cloud_b.normals) n = rotation * n;
  return cloud_b;
}

}  // namespace minemap
