#pragma once
// The run's dense map that follows the poses: each keyframe's coloured cloud (seed
// Algorithm 1 on its filtered depth) is kept in that keyframe's camera frame and placed
// with the keyframe's current pose when the map is assembled, so that bundle adjustment
// and loop closure move it. (ORB-SLAM dense forks freeze every cloud at insertion.)

#include <map>

#include "minemap/cloud/ray_grid.hpp"
#include "minemap/pipeline/pose_following_map.hpp"

namespace minemap::pipeline {

struct DenseMapConfig {
  // Every second pixel from 0.1 m to 6 m (the seed's range threshold keeps the far,
  // noisy returns out of the cloud).
  cloud::BackprojectionConfig backprojection{0.1f, 6.0f, 2};
  double keyframe_voxel_m = 0.02;  // each keyframe's cloud, in its own frame
  double output_voxel_m = 0.05;    // the assembled map (the occupancy resolution)
};

class DenseMap {
 public:
  // camera: the depth camera; rgb images are registered to it (same size).
  DenseMap(const PinholeCamera& camera, DenseMapConfig config = {});

  void add_keyframe(std::int64_t keyframe, double timestamp_s, const cv::Mat& depth_m,
                    const cv::Mat& rgb);
  // Every keyframe's cloud placed with its current pose, voxel-filtered (world frame).
  // Keyframes the poses do not know are left out.
  [[nodiscard]] PointCloud assemble(const KeyframePoses& poses) const;

  // The same clouds placed at other poses of their time stamps (ground truth, for the
  // completeness reference); nullopt leaves a keyframe out.
  [[nodiscard]] PointCloud assemble_at(
      const std::function<std::optional<Rigid3d>(double timestamp_s)>& poses) const;

  [[nodiscard]] std::size_t keyframes() const { return clouds_.size(); }
  [[nodiscard]] std::size_t stored_points() const;

 private:
  cloud::RayGrid rays_;
  DenseMapConfig config_;
  struct KeyframeCloud {
    double timestamp_s;
    PointCloud cloud;  // in the keyframe's camera frame
  };
  std::map<std::int64_t, KeyframeCloud> clouds_;
};

}  // namespace minemap::pipeline
