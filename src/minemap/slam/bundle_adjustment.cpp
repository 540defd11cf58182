#include "minemap/slam/bundle_adjustment.hpp"

#include <ceres/autodiff_cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Geometry>
#include <array>
#include <map>
#include <set>

namespace minemap::slam {

namespace {

// Ends a solve early, keeping the iterate, once stop_requested() says so.
class StopCallback : public ceres::IterationCallback {
 public:
  explicit StopCallback(std::function<bool()> stop_requested)
      : stop_requested_(std::move(stop_requested)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    if (stop_requested_ && stop_requested_()) stopped_ = true;
    return stopped_ ? ceres::SOLVER_TERMINATE_SUCCESSFULLY : ceres::SOLVER_CONTINUE;
  }
  [[nodiscard]] bool stopped() const { return stopped_; }

 private:
  std::function<bool()> stop_requested_;
  bool stopped_ = false;
};

template <int kResiduals>
struct ObservationCost {
  Eigen::Vector3d observed;  // u, v, u_right
  double sqrt_information;
  double fx, fy, cx, cy, bf;
  double sqrt_stereo_weight;

  template <typename T>
  bool operator()(const T* rotation, const T* translation, const T* point, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(rotation);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(translation);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> x(point);
    const Eigen::Matrix<T, 3, 1> p = q * x + t;
    const T inv_z = T(1.0) / p.z();
    const T u = T(fx) * p.x() * inv_z + T(cx);
    residual[0] = T(sqrt_information) * (T(observed.x()) - u);
    residual[1] = T(sqrt_information) * (T(observed.y()) - (T(fy) * p.y() * inv_z + T(cy)));
    if constexpr (kResiduals == 3) {
      residual[2] =
          T(sqrt_information * sqrt_stereo_weight) * (T(observed.z()) - (u - T(bf) * inv_z));
    }
    return true;
  }
};

struct PoseBlock {
  std::array<double, 4> rotation;  // Eigen order x y z w
  std::array<double, 3> translation;
};

PoseBlock to_block(const Rigid3d& pose) {
  const Eigen::Quaterniond& q = pose.rotation();
  return {{q.x(), q.y(), q.z(), q.w()},
          {pose.translation().x(), pose.translation().y(), pose.translation().z()}};
}

Rigid3d from_block(const PoseBlock& block) {
  const Eigen::Quaterniond q(block.rotation[3], block.rotation[0], block.rotation[1],
                             block.rotation[2]);
  return Rigid3d(q,
                 Eigen::Vector3d(block.translation[0], block.translation[1], block.translation[2]));
}

struct LocalWindow {
  std::set<KeyFrameId> optimized;
  std::set<KeyFrameId> fixed;
  std::set<MapPointId> points;
};

LocalWindow select_window(const MapStore& map, KeyFrameId newest, std::size_t max_keyframes) {
  LocalWindow window;
  window.optimized.insert(newest);
  for (KeyFrameId k : map.best_covisible(newest, max_keyframes)) window.optimized.insert(k);
  for (KeyFrameId k : window.optimized) {
    for (MapPointId p : map.keyframe(k).points) {
      if (p != kNoId) window.points.insert(p);
    }
  }
  for (MapPointId p : window.points) {
    for (const auto& [k, feature] : map.point(p).observations) {
      if (!window.optimized.contains(k)) window.fixed.insert(k);
    }
  }
  // The root anchors the world frame while nothing else is fixed.
  const KeyFrameId root = map.keyframes().begin()->first;
  if (window.fixed.empty() && window.optimized.contains(root) && window.optimized.size() > 1) {
    window.optimized.erase(root);
    window.fixed.insert(root);
  }
  return window;
}

struct Residual {
  ceres::ResidualBlockId id;
  MapPointId point;
  KeyFrameId keyframe;
  double threshold;
};

bool is_outlier(const ceres::Problem& problem, const Residual& r) {
  std::array<double, 3> value{};
  double cost = 0.0;
  problem.EvaluateResidualBlock(r.id, false, &cost, value.data(), nullptr);
  return 2.0 * cost > r.threshold;  // cost is half the squared whitened error
}

// Observations that stayed outliers, or were dropped in between, leave the map.
int erase_outliers(MapStore& map, const ceres::Problem& problem, const std::vector<Residual>& all,
                   const std::vector<Residual>& kept) {
  std::set<std::pair<MapPointId, KeyFrameId>> kept_pairs;
  for (const Residual& r : kept) {
    if (!is_outlier(problem, r)) kept_pairs.insert({r.point, r.keyframe});
  }
  int erased = 0;
  for (const Residual& r : all) {
    if (kept_pairs.contains({r.point, r.keyframe}) || !map.has_point(r.point)) continue;
    map.erase_observation(r.point, r.keyframe);
    ++erased;
  }
  return erased;
}

}  // namespace

std::unique_ptr<ceres::CostFunction> make_observation_cost(const Feature& feature,
                                                           double information,
                                                           const RgbdCamera& camera) {
  const Eigen::Vector3d observed(feature.pixel.x(), feature.pixel.y(), feature.u_right);
  const double s = std::sqrt(information);
  if (feature.has_depth()) {
    return std::make_unique<ceres::AutoDiffCostFunction<ObservationCost<3>, 3, 4, 3, 3>>(
        new ObservationCost<3>{observed, s, camera.fx, camera.fy, camera.cx, camera.cy, camera.bf,
                               std::sqrt(feature.stereo_weight)});
  }
  return std::make_unique<ceres::AutoDiffCostFunction<ObservationCost<2>, 2, 4, 3, 3>>(
      new ObservationCost<2>{observed, s, camera.fx, camera.fy, camera.cx, camera.cy, camera.bf,
                             1.0});
}

LocalBundleAdjustmentResult local_bundle_adjustment(MapStore& map, KeyFrameId newest,
                                                    const RgbdCamera& camera,
                                                    const LocalBundleAdjustmentConfig& config) {
  const LocalWindow window = select_window(map, newest, config.max_local_keyframes);
  LocalBundleAdjustmentResult result;
  result.keyframes = static_cast<int>(window.optimized.size());
  result.fixed_keyframes = static_cast<int>(window.fixed.size());
  result.points = static_cast<int>(window.points.size());
  if (window.optimized.empty() || window.points.empty()) return result;

  std::map<KeyFrameId, PoseBlock> poses;
  std::map<MapPointId, Eigen::Vector3d> points;
  ceres::Problem::Options problem_options;
  problem_options.enable_fast_removal = true;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (KeyFrameId k : window.optimized) poses[k] = to_block(map.keyframe(k).camera_from_world);
  for (KeyFrameId k : window.fixed) poses[k] = to_block(map.keyframe(k).camera_from_world);
  for (auto& [k, block] : poses) {
    problem.AddParameterBlock(block.rotation.data(), 4, new ceres::EigenQuaternionManifold);
    problem.AddParameterBlock(block.translation.data(), 3);
    if (window.fixed.contains(k)) {
      problem.SetParameterBlockConstant(block.rotation.data());
      problem.SetParameterBlockConstant(block.translation.data());
    }
  }
  std::vector<Residual> residuals;
  for (MapPointId p : window.points) {
    const MapPoint& point = map.point(p);
    Eigen::Vector3d& position = points[p] = point.position_world;
    for (const auto& [k, feature_index] : point.observations) {
      const Feature& feature =
          map.keyframe(k).frame.features[static_cast<std::size_t>(feature_index)];
      const double information = camera.level_information[static_cast<std::size_t>(feature.octave)];
      const double threshold = feature.has_depth() ? config.chi2_stereo : config.chi2_mono;
      PoseBlock& block = poses.at(k);
      const ceres::ResidualBlockId id = problem.AddResidualBlock(
          make_observation_cost(feature, information, camera).release(),
          new ceres::HuberLoss(std::sqrt(threshold)), block.rotation.data(),
          block.translation.data(), position.data());
      residuals.push_back({id, p, k, threshold});
    }
  }
  result.observations = static_cast<int>(residuals.size());

  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_SCHUR;
  options.logging_type = ceres::SILENT;
  options.num_threads = config.threads;
  options.max_num_iterations = config.first_iterations;
  StopCallback stop(config.stop_requested);
  if (config.stop_requested) {
    options.callbacks.push_back(&stop);
    options.update_state_every_iteration = true;
  }
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  result.initial_cost = summary.initial_cost;
  std::vector<Residual> kept;
  for (const Residual& r : residuals) {
    if (is_outlier(problem, r)) {
      problem.RemoveResidualBlock(r.id);
    } else {
      kept.push_back(r);
    }
  }
  options.max_num_iterations = config.second_iterations;
  result.stopped = stop.stopped();
  if (!result.stopped) ceres::Solve(options, &problem, &summary);
  result.stopped = stop.stopped();
  result.final_cost = summary.final_cost;

  for (KeyFrameId k : window.optimized) map.set_keyframe_pose(k, from_block(poses.at(k)));
  for (const auto& [p, position] : points) map.set_point_position(p, position);
  result.outliers_removed = erase_outliers(map, problem, residuals, kept);
  for (const auto& [p, position] : points) {
    if (map.has_point(p)) map.update_point_statistics(p);
  }
  return result;
}

}  // namespace minemap::slam
