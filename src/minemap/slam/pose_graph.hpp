#pragma once
// Pose-graph optimization over keyframe poses with Ceres, for loop correction (ORB-SLAM's
// essential-graph step, in SE(3) since RGB-D fixes the scale). Each edge measures the
// relative pose of two keyframes; the residual is the error transform
// measured^-1 * predicted as (translation, 2 x quaternion vector part), unit weights.

#include <map>
#include <set>
#include <vector>

#include "minemap/geometry/rigid3.hpp"
#include "minemap/slam/map_store.hpp"

namespace minemap::slam {

struct PoseGraphEdge {
  KeyFrameId from = kNoId;
  KeyFrameId to = kNoId;
  Rigid3d from_from_to;  // camera_from_world(from) * world_from_camera(to), as measured
  double weight = 1.0;
};

struct PoseGraphConfig {
  int max_iterations = 20;  // ORB-SLAM's essential graph: 20
  int threads = 1;          // one keeps runs reproducible
};

struct PoseGraphResult {
  std::map<KeyFrameId, Rigid3d> camera_from_world;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  int iterations = 0;
};

// Optimizes every pose of `camera_from_world` that is not in `fixed` (at least one pose
// should be fixed: the graph has a free gauge otherwise). Edges naming a pose not in the
// map throw std::invalid_argument.
[[nodiscard]] PoseGraphResult optimize_pose_graph(std::map<KeyFrameId, Rigid3d> camera_from_world,
                                                  const std::vector<PoseGraphEdge>& edges,
                                                  const std::set<KeyFrameId>& fixed,
                                                  const PoseGraphConfig& config = {});

// The relative pose an edge from `from` to `to` measures in the given poses.
[[nodiscard]] inline Rigid3d relative_pose(const Rigid3d& from_camera_from_world,
                                           const Rigid3d& to_camera_from_world) {
  return from_camera_from_world * to_camera_from_world.inverse();
}

}  // namespace minemap::slam
