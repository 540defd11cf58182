#pragma once
// Motion-only optimization: the camera pose that best explains 2D (and, with depth,
// virtual-stereo 3D) observations of known map points, by Gauss-Newton with Huber weights
// and the chi-square outlier classification of ORB-SLAM (four rounds).

#include <Eigen/Core>
#include <vector>

#include "minemap/geometry/rigid3.hpp"
#include "minemap/slam/frame.hpp"

namespace minemap::slam {

struct PoseObservation {
  Eigen::Vector3d point_world;
  Eigen::Vector2d pixel;  // undistorted
  double u_right = 0.0;   // virtual right-image u, used when has_depth
  bool has_depth = false;
  double information = 1.0;    // 1 / sigma^2 of the keypoint's octave
  double stereo_weight = 1.0;  // of the u_right residual
};

struct PoseOptimizerConfig {
  int rounds = 4;
  int iterations_per_round = 10;
  double chi2_mono = 5.991;    // 95 % for 2 degrees of freedom
  double chi2_stereo = 7.815;  // 95 % for 3 degrees of freedom
  int robust_rounds = 2;       // Huber in the first rounds, then plain least squares
};

struct PoseOptimizationResult {
  Rigid3d camera_from_world;
  std::vector<bool> inlier;
  int inliers = 0;
};

// The residual (observed minus predicted: u, v[, u_right] scaled by sqrt(stereo_weight))
// and its Jacobian with respect
// to a left perturbation camera_from_world <- exp(delta) * camera_from_world, delta =
// (rotation, translation). Rows beyond 2 are used only with depth.
struct PoseResidual {
  Eigen::Vector3d residual = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 3, 6> jacobian = Eigen::Matrix<double, 3, 6>::Zero();
  bool valid = false;  // point in front of the camera
};
[[nodiscard]] PoseResidual pose_residual(const PoseObservation& observation,
                                         const Rigid3d& camera_from_world,
                                         const RgbdCamera& camera);

// exp(delta) applied on the left, with delta = (rotation vector, translation).
[[nodiscard]] Rigid3d perturb_left(const Rigid3d& camera_from_world,
                                   const Eigen::Matrix<double, 6, 1>& delta);

[[nodiscard]] PoseOptimizationResult optimize_pose(const std::vector<PoseObservation>& observations,
                                                   const Rigid3d& initial_camera_from_world,
                                                   const RgbdCamera& camera,
                                                   const PoseOptimizerConfig& config = {});

}  // namespace minemap::slam
