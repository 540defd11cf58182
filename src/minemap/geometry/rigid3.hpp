#pragma once
// Rigid transforms whose names state their frames: c_from_a = c_from_b * b_from_a.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <vector>

namespace minemap {

// A rotation followed by a translation, mapping points of frame A into frame B
// when held in a variable named b_from_a.
class Rigid3d {
 public:
  Rigid3d() = default;
  // The quaternion is normalized here; callers validate user input beforehand.
  Rigid3d(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation);
  static Rigid3d from_matrix(const Eigen::Matrix4d& matrix);
  // The rotation taken as it is, not normalized again: for a unit quaternion read back from
  // a file that stored one, so that the round trip is exact to the bit.
  static Rigid3d from_unit(const Eigen::Quaterniond& unit_rotation,
                           const Eigen::Vector3d& translation);

  [[nodiscard]] const Eigen::Quaterniond& rotation() const { return rotation_; }
  [[nodiscard]] const Eigen::Vector3d& translation() const { return translation_; }
  [[nodiscard]] Eigen::Matrix3d rotation_matrix() const { return rotation_.toRotationMatrix(); }
  [[nodiscard]] Eigen::Matrix4d matrix() const;
  [[nodiscard]] Eigen::Isometry3d isometry() const;

  [[nodiscard]] Rigid3d inverse() const;
  // c_from_a = c_from_b * b_from_a
  [[nodiscard]] Rigid3d operator*(const Rigid3d& b_from_a) const;
  [[nodiscard]] Eigen::Vector3d operator*(const Eigen::Vector3d& point_a) const {
    return rotation_ * point_a + translation_;
  }

 private:
  Eigen::Quaterniond rotation_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation_ = Eigen::Vector3d::Zero();
};

// Pose between a (t = 0) and b (t = 1): SLERP of rotation, linear translation.
[[nodiscard]] Rigid3d interpolate(const Rigid3d& a, const Rigid3d& b, double t);

// Angle of the rotation part in radians, in [0, pi].
[[nodiscard]] double rotation_angle_rad(const Rigid3d& transform);

// The cross-product matrix: skew(a) * b == a.cross(b).
[[nodiscard]] inline Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d m;
  m << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return m;
}

// A pose with its time stamp, as in TUM trajectory files.
struct StampedPose {
  double timestamp_s = 0.0;
  Rigid3d world_from_camera;
};
using Trajectory = std::vector<StampedPose>;

}  // namespace minemap

namespace minemap {

// The pose at time t, interpolated between the two stamped poses around it;
// nullopt when t lies outside the trajectory or those poses are more than
// max_gap_s apart. The trajectory must be sorted by time.
[[nodiscard]] std::optional<Rigid3d> pose_at(const Trajectory& trajectory, double t,
                                             double max_gap_s);

}  // namespace minemap
