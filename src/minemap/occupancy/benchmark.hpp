#pragma once
// The occupancy benchmarks against liboctomap (issue benchmarks 1-3), shared by
// `bench_occupancy` and `minemap bench occupancy`: an analytic arched mine roadway rendered
// exactly into depth frames, and one run that times both maps on identical input.

#include <octomap/OcTree.h>

#include <Eigen/Geometry>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "minemap/cloud/ray_grid.hpp"
#include "minemap/geometry/camera.hpp"
#include "minemap/geometry/point_cloud.hpp"
#include "minemap/geometry/rigid3.hpp"
#include "minemap/occupancy/occupancy_map.hpp"

namespace minemap::occupancy {

// An endless arched tunnel along +x: flat floor at z = 0, vertical walls at y = +-half
// width up to the wall height, a semicircular roof.
struct ArchedTunnel {
  double half_width_m = 2.5;
  double wall_height_m = 3.0;
  // Distance along direction (any length) from an inside origin to the tunnel surface.
  [[nodiscard]] double distance(const Eigen::Vector3d& origin,
                                const Eigen::Vector3d& direction) const;
};

// 640x480 with a 62 x 49 degree field of view (the seed's depth camera class); other
// sizes keep the field of view.
[[nodiscard]] PinholeCamera roadway_camera(int width = 640, int height = 480);
// The camera x_m along the roadway, 1.6 m high, looking along it, pitched 10 degrees down
// and yawed slightly so that frames differ.
[[nodiscard]] Rigid3d roadway_pose(double x_m);
// Depth (z in the camera frame, metres) of the tunnel seen from the pose.
[[nodiscard]] cv::Mat render_roadway_depth(const ArchedTunnel& tunnel, const cloud::RayGrid& rays,
                                           const Rigid3d& world_from_camera);

// One rendered frame: the depth image and the same points in the world, for both maps.
struct RoadwayFrame {
  Rigid3d world_from_camera;
  cv::Mat depth_m;
  PointCloud points_world;
};
[[nodiscard]] RoadwayFrame roadway_frame(const cloud::RayGrid& rays, double x_m);

[[nodiscard]] octomap::Pointcloud to_octomap(const PointCloud& cloud);
[[nodiscard]] octomap::point3d to_octomap(const Eigen::Vector3d& p);

// Of the voxels either map knows, the fraction both classify alike (occupied / free);
// voxels only one map knows count as disagreements.
struct Agreement {
  double fraction = 1.0;
  std::size_t voxels = 0;
};
[[nodiscard]] Agreement classification_agreement(const OccupancyMap& ours,
                                                 const octomap::OcTree& theirs);

struct OctomapComparisonConfig {
  int width = 640, height = 480;     // the depth frame of benchmarks 1 and 2
  int repetitions = 5;               // times are medians of this many runs
  double agreement_length_m = 10.0;  // frames every spacing_m along the roadway
  double memory_length_m = 20.0;     // benchmark 3
  double spacing_m = 0.5;
  OccupancyConfig map;  // 0.05 m, 5 m range; OctoMap gets the same
};

// Benchmark 3: both maps after frames every spacing_m over a length of roadway, in bytes.
struct MapSizes {
  std::size_t frames = 0;
  std::size_t ours_bytes = 0, octomap_bytes = 0;  // memory_bytes(), OcTree::memoryUsage()
  std::size_t ours_file_bytes = 0, ours_ml_file_bytes = 0, ot_file_bytes = 0, bt_file_bytes = 0;
};
[[nodiscard]] MapSizes roadway_map_sizes(const OctomapComparisonConfig& config, double length_m);

// Times in seconds, sizes in bytes; "ours" runs with the TBB threads allowed (threads).
struct OctomapComparison {
  std::size_t rays = 0, downsampled_rays = 0;
  int threads = 0;
  double ours_s = 0, ours_single_thread_s = 0, octomap_s = 0;  // benchmark 1 (depth frame)
  double octomap_discretize_s = 0;                             // benchmark 2
  double ours_downsampled_s = 0, octomap_downsampled_s = 0;    // benchmark 2
  Agreement agreement;                                         // over agreement_length_m
  MapSizes sizes;                                              // over memory_length_m
};

// Benchmarks 1-3 side by side in one run on identical input (our map from the depth image
// with its pose, OctoMap's insertPointCloud from the same points in the world).
[[nodiscard]] OctomapComparison compare_with_octomap(const OctomapComparisonConfig& config);

// speedup (OctoMap time / ours, benchmark 1), agreement, ours_bytes, octomap_bytes, and
// every other figure (times in ms).
[[nodiscard]] nlohmann::json to_json(const OctomapComparison& c);

}  // namespace minemap::occupancy
