#pragma once
// Least-squares similarity between point sets (Umeyama 1991), as evo uses for alignment.

#include <Eigen/Core>
#include <vector>

#include "minemap/geometry/rigid3.hpp"

namespace minemap {

// target ≈ scale * rotation * source + translation
struct Similarity3d {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;

  [[nodiscard]] Eigen::Vector3d operator*(const Eigen::Vector3d& p) const {
    return scale * (rotation * p) + translation;
  }
  // Applies the similarity to a pose: rotation composes, position is mapped as a point.
  [[nodiscard]] Rigid3d apply(const Rigid3d& pose) const;
};

// Throws InputError with fewer than 3 pairs or degenerate (collinear) input.
[[nodiscard]] Similarity3d umeyama_alignment(const std::vector<Eigen::Vector3d>& source,
                                             const std::vector<Eigen::Vector3d>& target,
                                             bool with_scale);

}  // namespace minemap
