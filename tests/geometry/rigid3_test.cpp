#include "minemap/geometry/rigid3.hpp"

#include <gtest/gtest.h>

#include <random>

namespace minemap {
namespace {

Rigid3d random_pose(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Rigid3d(Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)),
                 Eigen::Vector3d(n(rng), n(rng), n(rng)));
}

TEST(Rigid3d, ComposesLikeMatrices) {
  std::mt19937 rng(1);
  for (int i = 0; i < 20; ++i) {
    const Rigid3d c_from_b = random_pose(rng), b_from_a = random_pose(rng);
    EXPECT_TRUE(
        (c_from_b * b_from_a).matrix().isApprox(c_from_b.matrix() * b_from_a.matrix(), 1e-12));
    const Eigen::Vector3d p(0.3, -1.2, 2.0);
    EXPECT_TRUE(((c_from_b * b_from_a) * p).isApprox(c_from_b * (b_from_a * p), 1e-12));
  }
}

TEST(Rigid3d, InverseUndoes) {
  std::mt19937 rng(2);
  for (int i = 0; i < 20; ++i) {
    const Rigid3d b_from_a = random_pose(rng);
    EXPECT_TRUE(
        (b_from_a.inverse() * b_from_a).matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-12));
    EXPECT_TRUE(b_from_a.inverse().matrix().isApprox(b_from_a.matrix().inverse(), 1e-12));
  }
}

TEST(Rigid3d, FromMatrixRoundTrip) {
  std::mt19937 rng(3);
  const Rigid3d pose = random_pose(rng);
  EXPECT_TRUE(Rigid3d::from_matrix(pose.matrix()).matrix().isApprox(pose.matrix(), 1e-12));
}

TEST(Rigid3d, InterpolationIsSlerpAndLerp) {
  const Rigid3d a(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0));
  const Rigid3d b(Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ())),
                  Eigen::Vector3d(2, 4, 6));
  const Rigid3d mid = interpolate(a, b, 0.25);
  EXPECT_NEAR(rotation_angle_rad(mid), 0.25, 1e-12);
  EXPECT_TRUE(mid.translation().isApprox(Eigen::Vector3d(0.5, 1.0, 1.5)));
  EXPECT_TRUE(interpolate(a, b, 0.0).matrix().isApprox(a.matrix()));
  EXPECT_TRUE(interpolate(a, b, 1.0).matrix().isApprox(b.matrix()));
}

TEST(Rigid3d, RotationAngleNearPi) {
  const Rigid3d r(Eigen::Quaterniond(Eigen::AngleAxisd(3.1, Eigen::Vector3d(1, 2, 3).normalized())),
                  Eigen::Vector3d::Zero());
  EXPECT_NEAR(rotation_angle_rad(r), 3.1, 1e-12);
}

TEST(PoseAt, InterpolatesInsideAndRefusesGapsAndOutside) {
  Trajectory t = {{0.0, Rigid3d()},
                  {1.0, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 0, 0))},
                  {5.0, Rigid3d()}};
  ASSERT_TRUE(pose_at(t, 0.5, 2.0).has_value());
  EXPECT_NEAR(pose_at(t, 0.5, 2.0)->translation().x(), 0.5, 1e-12);
  EXPECT_TRUE(pose_at(t, 1.0, 0.1).has_value());
  EXPECT_FALSE(pose_at(t, 3.0, 2.0).has_value());  // gap of 4 s
  EXPECT_FALSE(pose_at(t, -0.1, 2.0).has_value());
  EXPECT_FALSE(pose_at(t, 5.1, 2.0).has_value());
}

}  // namespace
}  // namespace minemap
