#include "live_setup.hpp"

#include <spdlog/spdlog.h>

#include "minemap/core/error.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/vehicle_config.hpp"
#include "minemap/pipeline/run.hpp"

namespace minemap::ros_node {

namespace {

io::RigConfig node_rig(const NodeParameters& p, const std::optional<PinholeCamera>& info) {
  if (!p.camera.empty()) {
    if (const std::optional<io::RigConfig> named = io::named_rig(p.camera)) return *named;
    return io::read_rig_config(p.camera);
  }
  if (!info) throw InputError("~camera: not set and no CameraInfo on " + p.camera_info_topic);
  io::RigConfig rig;
  rig.depth_camera = *info;
  return rig;
}

pipeline::RunConfig run_config(const NodeParameters& p, const io::RigConfig& rig) {
  pipeline::RunConfig config;
  config.rig = rig;
  if (p.filters == "none") {
    config.filters.clear();
  } else if (p.filters != "default") {
    throw InputError("~filters: '" + p.filters + "' is not default or none");
  }
  if (p.resolution_m < 0.01 || p.resolution_m > 1.0) {
    throw InputError("~resolution: " + std::to_string(p.resolution_m) + " is not in [0.01, 1]");
  }
  if (p.occupancy_every < 1 || p.occupancy_every > 100) {
    throw InputError("~occupancy_every: " + std::to_string(p.occupancy_every) +
                     " is not in [1, 100]");
  }
  config.slam.threaded = !p.single_threaded;
  config.slam.loop_closing.enabled = p.loop_closing;
  config.occupancy_every = p.occupancy_every;
  config.occupancy.occupancy.resolution_m = p.resolution_m;
  config.dense.output_voxel_m = p.resolution_m;
  if (!p.vehicle.empty()) config.vehicle = io::read_vehicle_config(p.vehicle);
  return config;
}

}  // namespace

std::unique_ptr<pipeline::LiveRun> make_live_run(const NodeParameters& p,
                                                 const std::optional<PinholeCamera>& camera_info,
                                                 pipeline::LiveCallbacks callbacks) {
  const io::RigConfig rig = node_rig(p, camera_info);
  const pipeline::RunConfig config = run_config(p, rig);
  if (p.queue < 1) throw InputError("~queue: " + std::to_string(p.queue) + " is not >= 1");
  pipeline::LiveRunConfig live;
  live.capacity = static_cast<std::size_t>(p.queue);
  live.map_period_s = p.map_period_s;
  live.floor_period_s = p.floor_period_s;
  const PinholeCamera& c = rig.color_camera();
  spdlog::info("minemap_ros: camera {}x{} fx {:.1f} fy {:.1f} ({}), {} SLAM, vehicle {}", c.width,
               c.height, c.fx, c.fy, p.camera.empty() ? p.camera_info_topic : p.camera,
               config.slam.threaded ? "threaded" : "single-threaded",
               config.vehicle ? config.vehicle->name : "none");
  return std::make_unique<pipeline::LiveRun>(config, live, std::move(callbacks));
}

}  // namespace minemap::ros_node
