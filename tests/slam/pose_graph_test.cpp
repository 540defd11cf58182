// The pose graph against known poses: exact relative measurements on a ring recover the true
// poses from a drifted start; a consistent graph does not move; a bad edge is refused.

#include "minemap/slam/pose_graph.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace minemap::slam {
namespace {

// camera_from_world of N poses on a circle of radius 10 m, looking along it, slightly rolling.
std::map<KeyFrameId, Rigid3d> ring(int n) {
  std::map<KeyFrameId, Rigid3d> poses;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * std::numbers::pi * i / n;
    const Eigen::Quaterniond r(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.05 * std::sin(3 * a), Eigen::Vector3d::UnitX()));
    const Rigid3d world_from_camera(
        r, Eigen::Vector3d(10 * std::cos(a), 10 * std::sin(a), 0.1 * (i % 2)));
    poses.emplace(i, world_from_camera.inverse());
  }
  return poses;
}

std::vector<PoseGraphEdge> ring_edges(const std::map<KeyFrameId, Rigid3d>& truth, bool close) {
  std::vector<PoseGraphEdge> edges;
  const int n = static_cast<int>(truth.size());
  for (int i = 0; i + 1 < n; ++i) {
    edges.push_back({i, i + 1, relative_pose(truth.at(i), truth.at(i + 1)), 1.0});
  }
  if (close) edges.push_back({n - 1, 0, relative_pose(truth.at(n - 1), truth.at(0)), 1.0});
  return edges;
}

double max_position_error(const std::map<KeyFrameId, Rigid3d>& a,
                          const std::map<KeyFrameId, Rigid3d>& b) {
  double worst = 0.0;
  for (const auto& [id, pose] : a) {
    worst =
        std::max(worst, (pose.inverse().translation() - b.at(id).inverse().translation()).norm());
  }
  return worst;
}

TEST(PoseGraph, ExactRingRecoversTheTruthFromADriftedStart) {
  const auto truth = ring(40);
  // Drift: every pose after the first turned a little more about the origin, and shifted.
  std::map<KeyFrameId, Rigid3d> drifted;
  for (const auto& [id, pose] : truth) {
    const double k = static_cast<double>(id) / 40.0;
    const Rigid3d drift(Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * k, Eigen::Vector3d::UnitZ())),
                        Eigen::Vector3d(1.5 * k, -0.8 * k, 0.3 * k));
    drifted.emplace(id, pose * drift.inverse());
  }
  ASSERT_GT(max_position_error(drifted, truth), 1.0);
  const PoseGraphResult r = optimize_pose_graph(drifted, ring_edges(truth, true), {0}, {50, 1});
  EXPECT_LT(max_position_error(r.camera_from_world, truth), 1e-5);
  EXPECT_LT(r.final_cost, 1e-10);
  EXPECT_GT(r.initial_cost, 1e-3);
}

TEST(PoseGraph, AConsistentGraphStaysPut) {
  const auto truth = ring(12);
  const PoseGraphResult r = optimize_pose_graph(truth, ring_edges(truth, true), {0});
  EXPECT_LT(max_position_error(r.camera_from_world, truth), 1e-9);
  EXPECT_LT(r.initial_cost, 1e-20);
}

TEST(PoseGraph, TheLoopEdgeSpreadsTheErrorAlongTheChain) {
  // Odometry says the ring does not close by 2 m; the loop edge says it does. The correction
  // is shared: no single edge takes it all.
  const auto truth = ring(30);
  auto edges = ring_edges(truth, false);
  edges[10].from_from_to =
      Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(2.0, 0, 0)) * edges[10].from_from_to;
  std::map<KeyFrameId, Rigid3d> chained{{0, truth.at(0)}};
  for (const PoseGraphEdge& e : edges)
    chained.emplace(e.to, e.from_from_to.inverse() * chained.at(e.from));
  edges.push_back({29, 0, relative_pose(truth.at(29), truth.at(0)), 1.0});
  const PoseGraphResult r = optimize_pose_graph(chained, edges, {0});
  EXPECT_LT(r.final_cost, 0.2 * r.initial_cost);
  double largest = 0.0;
  for (const PoseGraphEdge& e : edges) {
    const Rigid3d error = e.from_from_to.inverse() * relative_pose(r.camera_from_world.at(e.from),
                                                                   r.camera_from_world.at(e.to));
    largest = std::max(largest, error.translation().norm());
  }
  EXPECT_LT(largest, 0.5) << "one edge took most of the 2 m";
}

TEST(PoseGraph, AnEdgeToAnUnknownPoseIsRefused) {
  const auto truth = ring(4);
  EXPECT_THROW((void)optimize_pose_graph(truth, {{0, 9, Rigid3d(), 1.0}}, {0}),
               std::invalid_argument);
}

}  // namespace
}  // namespace minemap::slam
