#pragma once
// The point cloud value type shared by io, cloud, occupancy and eval.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "minemap/geometry/rigid3.hpp"

namespace minemap {

struct Rgb8 {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb8&, const Rgb8&) = default;
};

// Points with optional per-point colours and normals; an attribute is either
// empty or has exactly one entry per point.
struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<Rgb8> colors;
  std::vector<Eigen::Vector3f> normals;

  [[nodiscard]] std::size_t size() const { return points.size(); }
  [[nodiscard]] bool empty() const { return points.empty(); }
  [[nodiscard]] bool has_colors() const { return !colors.empty(); }
  [[nodiscard]] bool has_normals() const { return !normals.empty(); }
  void reserve(std::size_t n, bool with_colors, bool with_normals);
  // Appends all of other; both must carry the same attributes (or this one is empty).
  void append(const PointCloud& other);
  // Throws InputError when an attribute has the wrong length.
  void validate() const;
};

// The cloud expressed in frame B, given b_from_a; normals rotate with it.
[[nodiscard]] PointCloud transformed(const PointCloud& cloud_a, const Rigid3d& b_from_a);

}  // namespace minemap
