#include "minemap/slam/pose_optimizer.hpp"

#include <Eigen/Cholesky>
#include <cmath>

namespace minemap::slam {

namespace {

double chi2_of(const PoseResidual& r, const PoseObservation& o) {
  const double e2 = o.has_depth ? r.residual.squaredNorm() : r.residual.head<2>().squaredNorm();
  return e2 * o.information;
}

}  // namespace

PoseResidual pose_residual(const PoseObservation& o, const Rigid3d& camera_from_world,
                           const RgbdCamera& camera) {
  PoseResidual r;
  const Eigen::Vector3d p = camera_from_world * o.point_world;
  if (p.z() <= 1e-6) return r;
  r.valid = true;
  const double inv_z = 1.0 / p.z();
  const double u = camera.fx * p.x() * inv_z + camera.cx;
  const double v = camera.fy * p.y() * inv_z + camera.cy;
  r.residual.x() = o.pixel.x() - u;
  r.residual.y() = o.pixel.y() - v;
  Eigen::Matrix3d d_projection;  // d (u, v, u_right) / d p
  d_projection << camera.fx * inv_z, 0.0, -camera.fx * p.x() * inv_z * inv_z,  //
      0.0, camera.fy * inv_z, -camera.fy * p.y() * inv_z * inv_z,              //
      camera.fx * inv_z, 0.0, -camera.fx * p.x() * inv_z * inv_z + camera.bf * inv_z * inv_z;
  if (o.has_depth) {
    const double s = std::sqrt(o.stereo_weight);
    r.residual.z() = s * (o.u_right - (u - camera.bf * inv_z));
    d_projection.row(2) *= s;
  } else {
    d_projection.row(2).setZero();
  }
  Eigen::Matrix<double, 3, 6> d_point;  // d p / d delta for p <- exp(delta) p
  d_point.leftCols<3>() = -skew(p);
  d_point.rightCols<3>().setIdentity();
  r.jacobian = -d_projection * d_point;
  return r;
}

Rigid3d perturb_left(const Rigid3d& camera_from_world, const Eigen::Matrix<double, 6, 1>& delta) {
  const Eigen::Vector3d w = delta.head<3>();
  const double angle = w.norm();
  const Eigen::Quaterniond rotation = angle < 1e-12
                                          ? Eigen::Quaterniond::Identity()
                                          : Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle));
  return Rigid3d(rotation, delta.tail<3>()) * camera_from_world;
}

PoseOptimizationResult optimize_pose(const std::vector<PoseObservation>& observations,
                                     const Rigid3d& initial, const RgbdCamera& camera,
                                     const PoseOptimizerConfig& config) {
  PoseOptimizationResult result;
  result.camera_from_world = initial;
  result.inlier.assign(observations.size(), true);
  for (int round = 0; round < config.rounds; ++round) {
    const bool robust = round < config.robust_rounds;
    for (int iteration = 0; iteration < config.iterations_per_round; ++iteration) {
      Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
      int used = 0;
      for (std::size_t i = 0; i < observations.size(); ++i) {
        if (!result.inlier[i]) continue;
        const PoseObservation& o = observations[i];
        const PoseResidual r = pose_residual(o, result.camera_from_world, camera);
        if (!r.valid) continue;
        const double threshold = o.has_depth ? config.chi2_stereo : config.chi2_mono;
        const double chi2 = chi2_of(r, o);
        // Huber on the whitened error norm: weight 1 inside delta, delta / |e| beyond.
        double weight = o.information;
        if (robust && chi2 > threshold) weight *= std::sqrt(threshold / chi2);
        const int rows = o.has_depth ? 3 : 2;
        const auto j = r.jacobian.topRows(rows);
        h.noalias() += weight * j.transpose() * j;
        b.noalias() -= weight * j.transpose() * r.residual.head(rows);
        ++used;
      }
      if (used < 3) break;
      const Eigen::Matrix<double, 6, 1> delta = h.ldlt().solve(b);
      if (!delta.allFinite()) break;
      result.camera_from_world = perturb_left(result.camera_from_world, delta);
      if (delta.squaredNorm() < 1e-14) break;
    }
    result.inliers = 0;
    for (std::size_t i = 0; i < observations.size(); ++i) {
      const PoseObservation& o = observations[i];
      const PoseResidual r = pose_residual(o, result.camera_from_world, camera);
      const double threshold = o.has_depth ? config.chi2_stereo : config.chi2_mono;
      result.inlier[i] = r.valid && chi2_of(r, o) <= threshold;
      result.inliers += result.inlier[i] ? 1 : 0;
    }
    if (result.inliers < 10) break;
  }
  return result;
}

}  // namespace minemap::slam
