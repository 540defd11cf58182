#pragma once
// An occupancy map of a simulated world built straight from rendered depth and the true
// poses, without files: the reference input of the feasible-domain tests and benchmarks.

#include "minemap/occupancy/occupancy_map.hpp"
#include "minemap/sim/render.hpp"
#include "minemap/sim/world.hpp"

namespace minemap::pipeline {

struct SimMappingConfig {
  sim::RenderConfig render;
  std::size_t every = 4;      // integrate every n-th pose
  bool filter_depth = false;  // through the default depth filters (seed 3.2), in frame order
  occupancy::OccupancyConfig occupancy;
};

// Renders the OAK depth camera at every n-th pose (in parallel, integrated in order).
[[nodiscard]] occupancy::OccupancyMap map_simulated_route(const sim::World& world,
                                                          const Trajectory& poses,
                                                          const SimMappingConfig& config = {});

}  // namespace minemap::pipeline
