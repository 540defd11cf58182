#include "minemap/geometry/rigid3.hpp"

#include <algorithm>
#include <cmath>

namespace minemap {

Rigid3d::Rigid3d(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
    : rotation_(rotation.normalized()), translation_(translation) {}

Rigid3d Rigid3d::from_unit(const Eigen::Quaterniond& unit_rotation,
                           const Eigen::Vector3d& translation) {
  Rigid3d transform;
  transform.rotation_ = unit_rotation;
  transform.translation_ = translation;
  return transform;
}

Rigid3d Rigid3d::from_matrix(const Eigen::Matrix4d& matrix) {
  const Eigen::Matrix3d rotation = matrix.topLeftCorner<3, 3>();
  return Rigid3d(Eigen::Quaterniond(rotation), matrix.topRightCorner<3, 1>());
}

Eigen::Matrix4d Rigid3d::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation_matrix();
  m.topRightCorner<3, 1>() = translation_;
  return m;
}

Eigen::Isometry3d Rigid3d::isometry() const {
  Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
  iso.linear() = rotation_matrix();
  iso.translation() = translation_;
  return iso;
}

Rigid3d Rigid3d::inverse() const {
  const Eigen::Quaterniond inverse_rotation = rotation_.conjugate();
  return Rigid3d(inverse_rotation, -(inverse_rotation * translation_));
}

Rigid3d Rigid3d::operator*(const Rigid3d& b_from_a) const {
  return Rigid3d(rotation_ * b_from_a.rotation_, rotation_ * b_from_a.translation_ + translation_);
}

Rigid3d interpolate(const Rigid3d& a, const Rigid3d& b, double t) {
  return Rigid3d(a.rotation().slerp(t, b.rotation()),
                 (1.0 - t) * a.translation() + t * b.translation());
}

double rotation_angle_rad(const Rigid3d& transform) {
  // atan2 form is accurate near 0 and pi, unlike acos(w).
  const Eigen::Quaterniond& q = transform.rotation();
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

}  // namespace minemap

namespace minemap {

std::optional<Rigid3d> pose_at(const Trajectory& trajectory, double t, double max_gap_s) {
  const auto after =
      std::lower_bound(trajectory.begin(), trajectory.end(), t,
                       [](const StampedPose& p, double stamp) { return p.timestamp_s < stamp; });
  if (after == trajectory.end()) return std::nullopt;
  if (after->timestamp_s == t) return after->world_from_camera;
  if (after == trajectory.begin()) return std::nullopt;
  const auto before = after - 1;
  const double gap = after->timestamp_s - before->timestamp_s;
  if (gap > max_gap_s) return std::nullopt;
  return interpolate(before->world_from_camera, after->world_from_camera,
                     (t - before->timestamp_s) / gap);
}

}  // namespace minemap
