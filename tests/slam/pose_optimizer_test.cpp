#include "minemap/slam/pose_optimizer.hpp"

#include <gtest/gtest.h>

#include <random>

#include "synthetic_scene.hpp"

namespace minemap::slam {
namespace {

TEST(PoseResidual, AnalyticJacobianMatchesNumericalDerivative) {
  const RgbdCamera camera = test::test_camera();
  const Rigid3d pose = test::pose_from(0.1, -0.2, 0.3, {0.2, -0.1, 0.4});
  for (bool with_depth : {false, true}) {
    PoseObservation o{{0.4, -0.3, 2.5}, {300.0, 200.0}, 280.0, with_depth, 1.0};
    const PoseResidual analytic = pose_residual(o, pose, camera);
    ASSERT_TRUE(analytic.valid);
    const double h = 1e-6;
    for (int k = 0; k < 6; ++k) {
      Eigen::Matrix<double, 6, 1> delta = Eigen::Matrix<double, 6, 1>::Zero();
      delta[k] = h;
      const Eigen::Vector3d plus = pose_residual(o, perturb_left(pose, delta), camera).residual;
      const Eigen::Vector3d minus = pose_residual(o, perturb_left(pose, -delta), camera).residual;
      const Eigen::Vector3d numeric = (plus - minus) / (2.0 * h);
      for (int r = 0; r < (with_depth ? 3 : 2); ++r) {
        EXPECT_NEAR(analytic.jacobian(r, k), numeric[r], 1e-4 * (1.0 + std::abs(numeric[r])))
            << "row " << r << " column " << k << " depth " << with_depth;
      }
    }
  }
}

struct Correspondences {
  std::vector<PoseObservation> observations;
  std::vector<bool> is_outlier;
};

Correspondences noisy_correspondences(const Rigid3d& truth, double outlier_fraction,
                                      bool with_depth) {
  const RgbdCamera camera = test::test_camera();
  std::mt19937 random(7);
  std::uniform_real_distribution<double> x(-2.0, 2.0), y(-1.5, 1.5), z(1.0, 5.0), unit(0.0, 1.0),
      pixel_u(0.0, 640.0), pixel_v(0.0, 480.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  Correspondences c;
  while (c.observations.size() < 300) {
    const Eigen::Vector3d point_camera(x(random), y(random), z(random));
    const Eigen::Vector2d pixel = camera.project(point_camera);
    if (!camera.in_image(pixel)) continue;
    PoseObservation o;
    o.point_world = truth.inverse() * point_camera;
    o.has_depth = with_depth;
    const bool outlier = unit(random) < outlier_fraction;
    o.pixel = outlier ? Eigen::Vector2d(pixel_u(random), pixel_v(random))
                      : pixel + Eigen::Vector2d(noise(random), noise(random));
    o.u_right = o.pixel.x() - camera.bf / point_camera.z() + (outlier ? 0.0 : noise(random));
    c.observations.push_back(o);
    c.is_outlier.push_back(outlier);
  }
  return c;
}

TEST(OptimizePose, RecoversKnownPoseFromNoisyCorrespondencesWithOutliers) {
  const RgbdCamera camera = test::test_camera();
  const Rigid3d truth = test::pose_from(0.05, 0.3, -0.2, {0.3, 0.1, -0.2});
  for (bool with_depth : {false, true}) {
    const Correspondences c = noisy_correspondences(truth, 0.3, with_depth);
    // Start 10 cm and several degrees away, as a constant-velocity prediction might be.
    const Rigid3d initial = test::pose_from(0.0, 0.05, 0.05, {0.05, -0.05, 0.08}) * truth;
    const PoseOptimizationResult result = optimize_pose(c.observations, initial, camera);
    EXPECT_LT(test::translation_error(result.camera_from_world, truth), 0.01)
        << "depth " << with_depth;
    EXPECT_LT(rotation_angle_rad(result.camera_from_world * truth.inverse()), 0.2 * M_PI / 180.0);
    int flagged_correctly = 0;
    for (std::size_t i = 0; i < c.observations.size(); ++i) {
      flagged_correctly += result.inlier[i] == !c.is_outlier[i] ? 1 : 0;
    }
    EXPECT_GT(flagged_correctly, 0.9 * static_cast<double>(c.observations.size()));
  }
}

TEST(OptimizePose, TooFewObservationsLeaveThePoseAndReportNoInliers) {
  const RgbdCamera camera = test::test_camera();
  const Rigid3d start = test::pose_from(0.1, 0.0, 0.0, {0.0, 0.0, 0.0});
  const PoseOptimizationResult result = optimize_pose({}, start, camera);
  EXPECT_EQ(result.inliers, 0);
  EXPECT_TRUE(result.camera_from_world.matrix().isApprox(start.matrix()));
}

}  // namespace
}  // namespace minemap::slam
