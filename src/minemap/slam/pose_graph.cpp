#include "minemap/slam/pose_graph.hpp"

#include <ceres/autodiff_cost_function.h>
#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Geometry>
#include <stdexcept>
#include <string>

namespace minemap::slam {

namespace {

// Parameters of a pose: quaternion (x y z w, Eigen's order) and translation of camera_from_world.
struct PoseBlock {
  Eigen::Vector4d quaternion;
  Eigen::Vector3d translation;
};

class RelativePoseError {
 public:
  RelativePoseError(const Rigid3d& measured_from_from_to, double weight)
      : to_from_from_measured_(measured_from_from_to.inverse()), scale_(std::sqrt(weight)) {}

  template <typename T>
  bool operator()(const T* q_from, const T* t_from, const T* q_to, const T* t_to,
                  T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rotation_from(q_from);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> translation_from(t_from);
    const Eigen::Map<const Eigen::Quaternion<T>> rotation_to(q_to);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> translation_to(t_to);
    // predicted from_from_to = from_from_world * world_from_to.
    const Eigen::Quaternion<T> to_conjugate = rotation_to.conjugate();
    const Eigen::Quaternion<T> predicted_rotation = rotation_from * to_conjugate;
    const Eigen::Matrix<T, 3, 1> predicted_translation =
        translation_from - predicted_rotation * translation_to;
    // error = measured^-1 * predicted.
    const Eigen::Quaternion<T> inverse_rotation =
        to_from_from_measured_.rotation().template cast<T>();
    const Eigen::Quaternion<T> error_rotation = inverse_rotation * predicted_rotation;
    const Eigen::Matrix<T, 3, 1> error_translation =
        inverse_rotation * predicted_translation +
        to_from_from_measured_.translation().template cast<T>();
    // The quaternion's sign is free: take the one with w >= 0 so the error is small near 0.
    const T sign = error_rotation.w() < T(0) ? T(-1) : T(1);
    for (int i = 0; i < 3; ++i) {
      residual[i] = T(scale_) * error_translation[i];
      residual[3 + i] = T(2.0 * scale_) * sign * error_rotation.vec()[i];
    }
    return true;
  }

 private:
  Rigid3d to_from_from_measured_;
  double scale_;
};

PoseBlock to_block(const Rigid3d& pose) {
  const Eigen::Quaterniond q = pose.rotation().normalized();
  return {Eigen::Vector4d(q.x(), q.y(), q.z(), q.w()), pose.translation()};
}

Rigid3d from_block(const PoseBlock& block) {
  const Eigen::Quaterniond q(block.quaternion[3], block.quaternion[0], block.quaternion[1],
                             block.quaternion[2]);
  return Rigid3d(q.normalized(), block.translation);
}

}  // namespace

PoseGraphResult optimize_pose_graph(std::map<KeyFrameId, Rigid3d> camera_from_world,
                                    const std::vector<PoseGraphEdge>& edges,
                                    const std::set<KeyFrameId>& fixed,
                                    const PoseGraphConfig& config) {
  std::map<KeyFrameId, PoseBlock> blocks;
  for (const auto& [id, pose] : camera_from_world) blocks.emplace(id, to_block(pose));
  ceres::Problem::Options options;
  options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(options);
  ceres::EigenQuaternionManifold quaternion_manifold;
  for (const PoseGraphEdge& edge : edges) {
    const auto from = blocks.find(edge.from);
    const auto to = blocks.find(edge.to);
    if (from == blocks.end() || to == blocks.end()) {
      throw std::invalid_argument("pose graph edge " + std::to_string(edge.from) + " -> " +
                                  std::to_string(edge.to) + " names a keyframe not in the graph");
    }
    auto* cost = new ceres::AutoDiffCostFunction<RelativePoseError, 6, 4, 3, 4, 3>(
        new RelativePoseError(edge.from_from_to, edge.weight));
    problem.AddResidualBlock(cost, nullptr, from->second.quaternion.data(),
                             from->second.translation.data(), to->second.quaternion.data(),
                             to->second.translation.data());
  }
  PoseGraphResult result;
  for (auto& [id, block] : blocks) {
    if (!problem.HasParameterBlock(block.quaternion.data())) continue;  // no edge
    problem.SetManifold(block.quaternion.data(), &quaternion_manifold);
    if (fixed.contains(id)) {
      problem.SetParameterBlockConstant(block.quaternion.data());
      problem.SetParameterBlockConstant(block.translation.data());
    }
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  solver.max_num_iterations = config.max_iterations;
  solver.num_threads = config.threads;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  if (problem.NumResidualBlocks() > 0) ceres::Solve(solver, &problem, &summary);
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  result.iterations = static_cast<int>(summary.iterations.size());
  for (auto& [id, pose] : camera_from_world) pose = from_block(blocks.at(id));
  result.camera_from_world = std::move(camera_from_world);
  return result;
}

}  // namespace minemap::slam
