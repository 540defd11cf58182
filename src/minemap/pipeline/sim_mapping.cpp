#include "minemap/pipeline/sim_mapping.hpp"

#include <tbb/parallel_for.h>

#include "minemap/cloud/ray_grid.hpp"
#include "minemap/depth/filters.hpp"
#include "minemap/sim/rig.hpp"

namespace minemap::pipeline {

occupancy::OccupancyMap map_simulated_route(const sim::World& world, const Trajectory& poses,
                                            const SimMappingConfig& config) {
  const sim::Renderer renderer(sim::oak_rgb_camera(), config.render);
  const cloud::RayGrid rays(renderer.camera());
  occupancy::OccupancyMap map(config.occupancy);
  depth::DepthFilterChain filters(depth::default_chain());
  const std::size_t every = std::max<std::size_t>(1, config.every);
  constexpr std::size_t kBatch = 8;  // frames rendered together, then integrated in order
  std::vector<cv::Mat> depth(kBatch);
  for (std::size_t first = 0; first < poses.size(); first += every * kBatch) {
    const std::size_t count = std::min(kBatch, (poses.size() - first + every - 1) / every);
    tbb::parallel_for(std::size_t{0}, count, [&](std::size_t j) {
      const std::size_t i = first + j * every;
      depth[j] = renderer.render(world, poses[i].world_from_camera, i).depth_m;
    });
    for (std::size_t j = 0; j < count; ++j) {
      const cv::Mat frame = config.filter_depth ? filters.apply(depth[j]) : depth[j];
      map.integrate_depth(frame, rays, poses[first + j * every].world_from_camera);
    }
  }
  return map;
}

}  // namespace minemap::pipeline
