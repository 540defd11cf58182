#pragma once
// The real-mine mode: a scanned drift (a LiDAR point cloud) as the world. The
// cloud becomes oriented discs (normal and radius from its neighbours), a camera
// path follows the drift's centre line, and frames are rendered by splatting.

#include <Eigen/Core>
#include <filesystem>
#include <vector>

#include "minemap/cloud/nearest_neighbors.hpp"
#include "minemap/geometry/rigid3.hpp"
#include "minemap/sim/recording.hpp"

namespace minemap::sim {

struct ScanConfig {
  double voxel_m = 0.05;              // the render cloud's voxel grid
  std::size_t normal_neighbors = 12;  // for the normal (PCA) and the splat radius
  double radius_scale = 1.2;          // radius = scale * distance to the 4th neighbour
  double min_radius_m = 0.03, max_radius_m = 0.25;
  double camera_height_m = 1.5;  // above the local floor
  double slice_step_m = 0.5;     // centre line: one slice across the drift every step
  double smoothing_m = 3.0;      // moving average of the centre line, +-this
  double min_clearance_m = 0.5;  // every camera position this far from the scan
  std::size_t min_points = 2000;
  void validate() const;
};

struct ScanScene {
  std::vector<Eigen::Vector3f> points, normals;
  std::vector<float> radius_m;
  cloud::NearestNeighbors index;  // over points
};

// Reads and prepares the cloud. Throws InputError naming the file (missing,
// unreadable, fewer than min_points after downsampling).
[[nodiscard]] ScanScene load_scan(const std::filesystem::path& file, const ScanConfig& config);

// Points along the drift's centre line, camera_height_m above the floor, smoothed,
// cut to the longest stretch clear of the scan by min_clearance_m + 0.1 m.
[[nodiscard]] std::vector<Eigen::Vector3d> drift_centre_line(const ScanScene& scene,
                                                             const ScanConfig& config);

// Forward-looking poses at rate_hz and speed_mps along a 3D polyline; throws
// InputError when it is shorter than 6 m.
[[nodiscard]] Trajectory path_trajectory(const std::vector<Eigen::Vector3d>& path,
                                         const RigMotionConfig& motion);

// Smallest distance from a camera position to the scan.
[[nodiscard]] double min_clearance_m(const ScanScene& scene, const Trajectory& trajectory);

// Depth (sensor model of config.depth) and headlamp-lit RGB by splatting the scene.
[[nodiscard]] RenderedFrame render_scan_frame(const ScanScene& scene, const PinholeCamera& camera,
                                              const RenderConfig& config, const NoiseTable& texture,
                                              const Rigid3d& world_from_camera,
                                              std::uint64_t frame_index);

struct ScanRecordingConfig {
  std::filesystem::path cloud;
  ScanConfig scan;
  RigMotionConfig motion;  // speed, rate, max_frames (0: the whole drift)
  RenderConfig render;     // seed, texture contrast, depth sensor
};

// Loads the scan, plans the path (InputError when the camera would leave the
// drift) and writes the recording like write_recording.
RecordingSummary write_scan_recording(const std::filesystem::path& out,
                                      const ScanRecordingConfig& config);

}  // namespace minemap::sim
