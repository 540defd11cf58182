#pragma once
// Local bundle adjustment with Ceres: the newest keyframe, its covisible neighbours and the
// points they see are optimized; keyframes that also see those points are held fixed.
// Poses use Ceres' EigenQuaternionManifold; residuals are the whitened reprojection error
// plus the RGB-D virtual-stereo coordinate, under a Huber loss.

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <functional>
#include <memory>

#include "minemap/slam/frame.hpp"
#include "minemap/slam/map_store.hpp"

namespace minemap::slam {

struct LocalBundleAdjustmentConfig {
  std::size_t max_local_keyframes = 20;  // best covisible neighbours of the newest keyframe
  int first_iterations = 5;              // as ORB-SLAM: optimize, drop outliers, optimize
  int second_iterations = 10;
  double chi2_mono = 5.991;
  double chi2_stereo = 7.815;
  int threads = 1;  // one thread keeps runs reproducible
  // Threaded mode: asked between iterations; true ends the adjustment with the iterate so
  // far (ORB-SLAM's abort when a new keyframe arrives). Empty: never.
  std::function<bool()> stop_requested;
};

struct LocalBundleAdjustmentResult {
  int keyframes = 0;  // optimized
  int fixed_keyframes = 0;
  int points = 0;
  int observations = 0;
  int outliers_removed = 0;  // observations erased after the second pass
  double initial_cost = 0.0;
  double final_cost = 0.0;
  bool stopped = false;  // by stop_requested
};

[[nodiscard]] LocalBundleAdjustmentResult local_bundle_adjustment(
    MapStore& map, KeyFrameId newest, const RgbdCamera& camera,
    const LocalBundleAdjustmentConfig& config = {});

// The residual block of one observation: parameters (quaternion x y z w of
// camera_from_world, its translation, the point in world), three residuals (the
// third, u_right, is 0 with a zero Jacobian row without depth).
[[nodiscard]] std::unique_ptr<ceres::CostFunction> make_observation_cost(const Feature& feature,
                                                                         double information,
                                                                         const RgbdCamera& camera);

}  // namespace minemap::slam
