#include "minemap/pipeline/integrate_recording.hpp"

#include <chrono>

#include "minemap/cloud/ray_grid.hpp"
#include "minemap/core/error.hpp"
#include "minemap/io/tum_dataset.hpp"

namespace minemap::pipeline {

IntegrateResult integrate_recording(const std::filesystem::path& folder, const io::RigConfig& rig,
                                    const Trajectory& poses, const IntegrateConfig& config) {
  const io::TumDataset dataset = io::TumDataset::open(folder, {0.02, rig.depth_scale});
  const cloud::RayGrid rays(rig.depth_camera);
  depth::DepthFilterChain filters(config.filters);
  IntegrateResult result{occupancy::OccupancyMap(config.occupancy), 0, 0, 0.0};
  std::size_t with_pose = 0;
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    const auto pose = pose_at(poses, dataset.timestamp(i), config.max_time_difference_s);
    if (!pose) {
      ++result.frames_without_pose;
      continue;
    }
    if (with_pose++ % std::max<std::size_t>(1, config.every) != 0) continue;
    const io::RgbdFrame frame = dataset.load(i);
    const cv::Mat depth = config.filters.empty() ? frame.depth_m : filters.apply(frame.depth_m);
    const auto start = std::chrono::steady_clock::now();
    result.map.integrate_depth(depth, rays, *pose);
    result.integration_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ++result.frames_integrated;
  }
  if (result.frames_integrated == 0) {
    throw InputError(folder.string() + ": no frame has a trajectory pose within " +
                     std::to_string(config.max_time_difference_s) + " s of its time stamp");
  }
  return result;
}

}  // namespace minemap::pipeline
