#include "minemap/slam/bundle_adjustment.hpp"

#include <ceres/loss_function.h>
#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/sized_cost_function.h>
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

// The whitened error of one observation, (u, v, u_right) observed minus projected, with its
// Jacobians in closed form: parameters are the quaternion (x y z w) of camera_from_world, its
// translation and the point in world. Always three residuals, so that every row block of the
// problem has one size and Ceres takes its fixed-size Schur kernels (3, 3, 3); without depth
// the third is 0 with a zero Jacobian row, which changes neither cost nor step.
class ObservationCost final : public ceres::SizedCostFunction<3, 4, 3, 3> {
 public:
  ObservationCost(const Eigen::Vector3d& observed, double sqrt_information,
                  double sqrt_stereo_weight, bool with_depth, const RgbdCamera& camera)
      : observed_(observed),
        weight_(sqrt_information, sqrt_information,
                with_depth ? sqrt_information * sqrt_stereo_weight : 0.0),
        fx_(camera.fx),
        fy_(camera.fy),
        cx_(camera.cx),
        cy_(camera.cy),
        bf_(camera.bf) {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> v(parameters[0]);  // the quaternion's vector part
    const double w = parameters[0][3];
    const Eigen::Map<const Eigen::Vector3d> t(parameters[1]);
    const Eigen::Map<const Eigen::Vector3d> x(parameters[2]);
    // Eigen's q * x for a unit quaternion: x + w uv + v x uv, uv = 2 v x x.
    const Eigen::Vector3d uv = 2.0 * v.cross(x);
    const Eigen::Vector3d p = x + w * uv + v.cross(uv) + t;
    const double inv_z = 1.0 / p.z();
    const double u = fx_ * p.x() * inv_z + cx_;
    const Eigen::Vector3d projected(u, fy_ * p.y() * inv_z + cy_, u - bf_ * inv_z);
    Eigen::Map<Eigen::Vector3d> r(residuals);
    r = weight_.cwiseProduct(observed_ - projected);
    if (jacobians == nullptr) return true;
    // d residual / d p: minus the weighted Jacobian of the projection.
    Eigen::Matrix3d d_p;
    const double inv_z2 = inv_z * inv_z;
    d_p << fx_ * inv_z, 0.0, -fx_ * p.x() * inv_z2,  //
        0.0, fy_ * inv_z, -fy_ * p.y() * inv_z2,     //
        fx_ * inv_z, 0.0, (bf_ - fx_ * p.x()) * inv_z2;
    d_p = -(weight_.asDiagonal() * d_p);
    if (jacobians[0] != nullptr) {
      // d (R(q) x) / d v and / d w, differentiating the formula above.
      Eigen::Matrix<double, 3, 4> d_q;
      d_q.leftCols<3>() =
          -2.0 * w * skew(x) + 2.0 * (v * x.transpose() + v.dot(x) * Eigen::Matrix3d::Identity() -
                                      2.0 * x * v.transpose());
      d_q.col(3) = uv;
      Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> j(jacobians[0]);
      j = d_p * d_q;
    }
    if (jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> j(jacobians[1]);
      j = d_p;
    }
    if (jacobians[2] != nullptr) {
      const Eigen::Quaterniond q(w, v.x(), v.y(), v.z());
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> j(jacobians[2]);
      j = d_p * q.toRotationMatrix();
    }
    return true;
  }

 private:
  Eigen::Vector3d observed_;  // u, v, u_right
  Eigen::Vector3d weight_;    // whitening of each residual; 0 for u_right without depth
  double fx_, fy_, cx_, cy_, bf_;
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
  const Eigen::Vector3d observed(feature.pixel.x(), feature.pixel.y(),
                                 feature.has_depth() ? feature.u_right : 0.0);
  return std::make_unique<ObservationCost>(
      observed, std::sqrt(information),
      std::sqrt(feature.has_depth() ? feature.stereo_weight : 1.0), feature.has_depth(), camera);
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
  // One Huber loss per threshold, shared by the residuals (the problem counts its users and
  // deletes it with the last), made on first use so that none is left unowned.
  ceres::LossFunction* mono_loss = nullptr;
  ceres::LossFunction* stereo_loss = nullptr;
  const auto loss_for = [&](bool with_depth) {
    ceres::LossFunction*& loss = with_depth ? stereo_loss : mono_loss;
    if (loss == nullptr) {
      loss = new ceres::HuberLoss(std::sqrt(with_depth ? config.chi2_stereo : config.chi2_mono));
    }
    return loss;
  };
  for (MapPointId p : window.points) {
    const MapPoint& point = map.point(p);
    Eigen::Vector3d& position = points[p] = point.position_world;
    for (const auto& [k, feature_index] : point.observations) {
      const Feature& feature =
          map.keyframe(k).frame.features[static_cast<std::size_t>(feature_index)];
      const double information = camera.level_information[static_cast<std::size_t>(feature.octave)];
      const double threshold = feature.has_depth() ? config.chi2_stereo : config.chi2_mono;
      PoseBlock& block = poses.at(k);
      const ceres::ResidualBlockId id =
          problem.AddResidualBlock(make_observation_cost(feature, information, camera).release(),
                                   loss_for(feature.has_depth()), block.rotation.data(),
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
