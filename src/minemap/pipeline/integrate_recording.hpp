#pragma once
// `minemap map integrate`: a recording's depth frames with given poses into an occupancy
// map, frame by frame in order (the path to compare against other tools, such as OctoMap on
// the same frames).

#include <filesystem>

#include "minemap/depth/filters.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/occupancy/occupancy_map.hpp"

namespace minemap::pipeline {

struct IntegrateConfig {
  std::size_t every = 1;                    // every n-th frame that has a pose
  std::vector<depth::FilterStage> filters;  // empty: raw depth
  double max_time_difference_s = 0.02;      // frame to trajectory pose association
  occupancy::OccupancyConfig occupancy;
};

struct IntegrateResult {
  occupancy::OccupancyMap map;
  std::size_t frames_integrated = 0;
  std::size_t frames_without_pose = 0;
  double integration_seconds = 0.0;
};

// Throws InputError when no frame associates with a pose.
[[nodiscard]] IntegrateResult integrate_recording(const std::filesystem::path& dataset,
                                                  const io::RigConfig& rig,
                                                  const Trajectory& world_from_camera,
                                                  const IntegrateConfig& config);

}  // namespace minemap::pipeline
