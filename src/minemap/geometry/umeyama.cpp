#include "minemap/geometry/umeyama.hpp"

#include <Eigen/SVD>
#include <string>

#include "minemap/core/error.hpp"

namespace minemap {

Rigid3d Similarity3d::apply(const Rigid3d& pose) const {
  const Eigen::Quaterniond q(rotation);
  return Rigid3d(q * pose.rotation(), (*this) * pose.translation());
}

Similarity3d umeyama_alignment(const std::vector<Eigen::Vector3d>& source,
                               const std::vector<Eigen::Vector3d>& target, bool with_scale) {
  if (source.size() != target.size()) {
    throw InputError("alignment: " + std::to_string(source.size()) + " source points but " +
                     std::to_string(target.size()) + " target points");
  }
  const std::size_t n = source.size();
  if (n < 3) throw InputError("alignment: needs at least 3 point pairs, got " + std::to_string(n));

  Eigen::Vector3d mean_source = Eigen::Vector3d::Zero(), mean_target = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    mean_source += source[i];
    mean_target += target[i];
  }
  mean_source /= static_cast<double>(n);
  mean_target /= static_cast<double>(n);

  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double variance_source = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d s = source[i] - mean_source;
    covariance += (target[i] - mean_target) * s.transpose();
    variance_source += s.squaredNorm();
  }
  covariance /= static_cast<double>(n);
  variance_source /= static_cast<double>(n);

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d singular = svd.singularValues();
  if (singular(1) < 1e-12 * std::max(1.0, singular(0))) {
    throw InputError("alignment: points are degenerate (collinear or coincident)");
  }
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) s(2, 2) = -1.0;

  Similarity3d result;
  result.rotation = svd.matrixU() * s * svd.matrixV().transpose();
  result.scale = with_scale ? (singular.asDiagonal() * s).trace() / variance_source : 1.0;
  result.translation = mean_target - result.scale * result.rotation * mean_source;
  return result;
}

}  // namespace minemap
