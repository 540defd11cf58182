#include "minemap/sim/recording.hpp"

#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/image_io.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/sim/occupancy_grid.hpp"

namespace minemap::sim {

namespace fs = std::filesystem;

namespace {

std::string stamp(double t) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6f", t);
  return buffer;
}

std::string frame_name(std::size_t i) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%06zu.png", i);
  return buffer;
}

const char* lighting_name(Lighting l) {
  return l == Lighting::kLit ? "lit" : l == Lighting::kUneven ? "uneven" : "dark";
}

nlohmann::json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// The feasibility course's features, as Roadway::features: kind, box, route distance,
// and the design values of the kind.
nlohmann::json course_json(const Roadway& roadway) {
  nlohmann::json features = nlohmann::json::array();
  for (const CourseFeature& f : roadway.features) {
    nlohmann::json j = {{"kind", course_feature_name(f.kind)},
                        {"center", vec(f.center)},
                        {"half_extents", vec(f.half_extents)},
                        {"yaw_rad", f.yaw_rad},
                        {"route_s_m", f.route_s_m},
                        {"on_route", f.on_route},
                        {"obstacles", f.obstacles}};
    if (f.clear_width_m > 0.0) j["clear_width_m"] = f.clear_width_m;
    if (f.clearance_m > 0.0) j["clearance_m"] = f.clearance_m;
    if (f.rise_m > 0.0) j["rise_m"] = f.rise_m;
    if (f.slope_length_m > 0.0) j["slope_length_m"] = f.slope_length_m;
    if (f.top_length_m > 0.0) j["top_length_m"] = f.top_length_m;
    features.push_back(std::move(j));
  }
  nlohmann::json route = nlohmann::json::array();
  for (const Eigen::Vector2d& p : roadway.route_xy) route.push_back({p.x(), p.y()});
  return {{"route_xy", route}, {"features", features}};
}

}  // namespace

nlohmann::json roadway_config_json(const RoadwayConfig& c) {
  const char* section = c.section == SectionKind::kRectangular ? "rectangular"
                        : c.section == SectionKind::kArched    ? "arched"
                                                               : "from_seed";
  return {{"seed", c.seed},
          {"layout", c.layout == LayoutKind::kLoop ? "loop" : "roadway"},
          {"length_m", c.length_m},
          {"section", section},
          {"width_m", c.width_m},
          {"height_m", c.height_m},
          {"curve_fraction", c.curve_fraction},
          {"junction_spacing_m", c.junction_spacing_m},
          {"loop_spacing_m", c.loop_spacing_m},
          {"rib_spacing_m", c.rib_spacing_m},
          {"furniture", c.furniture},
          {"feasibility_course", c.feasibility_course}};
}

std::optional<RoadwayConfig> recorded_roadway_config(const std::filesystem::path& recording) {
  const std::filesystem::path file = recording / "metadata.json";
  if (!std::filesystem::exists(file)) return std::nullopt;
  std::ifstream in(file);
  const nlohmann::json meta = nlohmann::json::parse(in, nullptr, false);
  if (meta.is_discarded() || !meta.is_object() || !meta.contains("roadway_config")) {
    return std::nullopt;
  }
  try {
    const nlohmann::json& j = meta.at("roadway_config");
    RoadwayConfig c;
    c.seed = j.at("seed").get<std::uint64_t>();
    c.layout =
        j.at("layout").get<std::string>() == "loop" ? LayoutKind::kLoop : LayoutKind::kRoadway;
    c.length_m = j.at("length_m").get<double>();
    const std::string section = j.at("section").get<std::string>();
    c.section = section == "rectangular" ? SectionKind::kRectangular
                : section == "arched"    ? SectionKind::kArched
                                         : SectionKind::kFromSeed;
    c.width_m = j.at("width_m").get<double>();
    c.height_m = j.at("height_m").get<double>();
    c.curve_fraction = j.at("curve_fraction").get<double>();
    c.junction_spacing_m = j.at("junction_spacing_m").get<double>();
    c.loop_spacing_m = j.at("loop_spacing_m").get<double>();
    c.rib_spacing_m = j.at("rib_spacing_m").get<double>();
    c.furniture = j.at("furniture").get<bool>();
    c.feasibility_course = j.at("feasibility_course").get<bool>();
    c.validate();
    return c;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file.string() + ": roadway_config: " + e.what());
  }
}

namespace {

nlohmann::json metadata(const RecordingConfig& c, const Roadway& roadway,
                        const RecordingSummary& summary) {
  const RoadwaySummary& r = roadway.summary;
  nlohmann::json out = {
      {"generator", "minemap sim"},
      {"preset", c.preset},
      {"roadway_config", roadway_config_json(c.roadway)},
      {"seed", c.roadway.seed},
      {"world",
       {{"layout", c.roadway.layout == LayoutKind::kLoop ? "loop" : "roadway"},
        {"length_m", c.roadway.length_m},
        {"section", r.section},
        {"width_m", c.roadway.width_m},
        {"height_m", c.roadway.height_m},
        {"network_length_m", r.network_length_m},
        {"cells", r.cells},
        {"curves", r.curves},
        {"t_junctions", r.t_junctions},
        {"cross_junctions", r.cross_junctions},
        {"obstacles", r.obstacles},
        {"thin_obstacles", r.thin_obstacles},
        {"rib_spacing_m", c.roadway.rib_spacing_m},
        {"furniture", c.roadway.furniture},
        {"feasibility_course", c.roadway.feasibility_course},
        {"bounds_min", {roadway.world.bounds_min().x(), roadway.world.bounds_min().y(), 0.0}},
        {"bounds_max",
         {roadway.world.bounds_max().x(), roadway.world.bounds_max().y(),
          roadway.world.bounds_max().z()}}}},
      {"conditions",
       {{"lighting", lighting_name(c.render.lighting)},
        {"dust_density", c.render.dust_density},
        {"texture_contrast", c.render.texture_contrast},
        {"motion_blur_samples", c.render.motion_blur_samples}}},
      {"rig",
       {{"mount", c.motion.mount == RigMount::kVehicle ? "vehicle" : "handheld"},
        {"speed_mps", c.motion.speed_mps},
        {"rate_hz", c.motion.rate_hz},
        {"out_and_back", c.motion.out_and_back},
        {"motion_seed", c.motion_seed.value_or(c.roadway.seed)},
        {"closed_loop", roadway.closed_route}}},
      {"depth_sensor",
       {{"baseline_m", c.render.depth.baseline_m},
        {"disparity_noise_px", c.render.depth.disparity_noise_px},
        {"subpixel_levels", c.render.depth.subpixel_levels},
        {"min_range_m", c.render.depth.min_range_m},
        {"max_range_m", c.render.depth.max_range_m},
        {"depth_scale", 5000.0}}},
      {"frames", summary.frames},
      {"duration_s", summary.duration_s},
      {"path_length_m", summary.path_length_m},
      {"stereo", c.stereo},
      {"ir_pattern", c.ir_pattern},
      {"occupancy_resolution_m", c.occupancy_resolution_m}};
  // Only when set, so that ordinary recordings stay as they were.
  if (c.motion.shake != 1.0) out["rig"]["shake"] = c.motion.shake;
  return out;
}

}  // namespace

void prepare_output_folder(const fs::path& out, bool overwrite) {
  if (fs::exists(out)) {
    if (!fs::is_directory(out)) throw InputError(at_file(out, "exists and is not a folder"));
    if (!fs::is_empty(out) && !overwrite) {
      throw InputError(at_file(out, "output folder exists and is not empty (use --force)"));
    }
    for (const char* sub : {"rgb", "depth", "left", "right"}) fs::remove_all(out / sub);
  }
  io::ensure_directory(out);
}

RecordingSummary write_frame_sequence(const fs::path& out, const Trajectory& trajectory,
                                      bool stereo, const FrameRenderFn& render,
                                      const SensorTiming& timing) {
  for (const char* sub : {"rgb", "depth"}) io::ensure_directory(out / sub);
  if (stereo) {
    for (const char* sub : {"left", "right"}) io::ensure_directory(out / sub);
  }
  const auto start = std::chrono::steady_clock::now();
  tbb::parallel_for(std::size_t{0}, trajectory.size(), [&](std::size_t i) {
    const FrameImages frame = render(i);
    io::write_image(out / "rgb" / frame_name(i), frame.rgb);
    io::write_image(out / "depth" / frame_name(i), io::depth_to_u16(frame.depth_m, 5000.0));
    if (stereo) {
      io::write_image(out / "left" / frame_name(i), frame.left);
      io::write_image(out / "right" / frame_name(i), frame.right);
    }
  });
  RecordingSummary summary;
  summary.render_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  summary.frames = trajectory.size();
  std::string rgb = "# color images\n# timestamp filename\n";
  std::string depth = "# depth maps (16-bit PNG, 5000 units per metre)\n# timestamp filename\n";
  std::string left = "# timestamp filename\n", right = left;
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    const std::string t = stamp(trajectory[i].timestamp_s);
    const std::string td = stamp(trajectory[i].timestamp_s + timing.depth_delay_s);
    rgb += t + " rgb/" + frame_name(i) + "\n";
    depth += td + " depth/" + frame_name(i) + "\n";
    left += td + " left/" + frame_name(i) + "\n";
    right += td + " right/" + frame_name(i) + "\n";
    if (i > 0) {
      summary.path_length_m += (trajectory[i].world_from_camera.translation() -
                                trajectory[i - 1].world_from_camera.translation())
                                   .norm();
    }
  }
  io::write_text_atomically(out / "rgb.txt", rgb);
  io::write_text_atomically(out / "depth.txt", depth);
  if (stereo) {
    io::write_text_atomically(out / "left.txt", left);
    io::write_text_atomically(out / "right.txt", right);
  }
  io::write_tum_trajectory(out / "groundtruth.txt", trajectory);
  io::RigConfig rig = oak_rig(stereo);
  rig.color_readout_s = timing.color_readout_s;
  rig.depth_synchronized = timing.depth_delay_s == 0.0;
  io::write_rig_config(out / "camera.yaml", rig);
  summary.duration_s = trajectory.empty() ? 0.0 : trajectory.back().timestamp_s;
  return summary;
}

namespace {

// The pose at any time t by interpolating the trajectory (extrapolating its end segments).
RigMotion interpolated_motion(const Trajectory& trajectory) {
  return [&trajectory](double t) {
    if (trajectory.size() < 2) return trajectory.front().world_from_camera;
    const auto after =
        std::upper_bound(trajectory.begin() + 1, trajectory.end() - 1, t,
                         [](double time, const StampedPose& p) { return time < p.timestamp_s; });
    const StampedPose& b = *after;
    const StampedPose& a = *(after - 1);
    return interpolate(a.world_from_camera, b.world_from_camera,
                       (t - a.timestamp_s) / (b.timestamp_s - a.timestamp_s));
  };
}

}  // namespace

RecordingSummary write_frames(const fs::path& out, const World& world, const Trajectory& trajectory,
                              const RecordingConfig& config, const RigMotion& motion) {
  const Renderer renderer(oak_rgb_camera(), config.render);
  const io::StereoPair stereo = oak_stereo_pair();
  const Rigid3d rgb_from_left;  // the left mono camera sits at the rig origin
  const SensorTiming timing{config.render.color_readout_s, config.render.depth_delay_s};
  const bool timed = timing.color_readout_s > 0.0 || timing.depth_delay_s > 0.0;
  const RigMotion pose_at = motion ? motion : interpolated_motion(trajectory);
  return write_frame_sequence(
      out, trajectory, config.stereo,
      [&](std::size_t i) {
        const double t = trajectory[i].timestamp_s;
        const Rigid3d* previous = i > 0 ? &trajectory[i - 1].world_from_camera : nullptr;
        const RenderedFrame frame =
            timed ? renderer.render(
                        world, [&](double dt) { return pose_at(t + dt); }, i,
                        previous ? t - trajectory[i - 1].timestamp_s : 0.0)
                  : renderer.render(world, trajectory[i].world_from_camera, i, previous);
        FrameImages images{frame.rgb, frame.depth_m, {}, {}};
        if (config.stereo) {
          // The stereo pair is the depth sensor: it is exposed with the depth image.
          const Rigid3d pose =
              timed ? pose_at(t + timing.depth_delay_s) : trajectory[i].world_from_camera;
          const Rigid3d left = pose * rgb_from_left;
          const Rigid3d right = left * stereo.right_from_left.inverse();
          const Rigid3d projector = interpolate(left, right, 0.5);
          images.left =
              renderer.render_mono(world, stereo.left, left, projector, config.ir_pattern, i, 101);
          images.right = renderer.render_mono(world, stereo.right, right, projector,
                                              config.ir_pattern, i, 102);
        }
        return images;
      },
      timing);
}

RecordingSummary write_recording(const fs::path& out, const RecordingConfig& config) {
  config.render.validate();
  config.motion.validate();
  const Roadway roadway = generate_roadway(config.roadway);
  RigMotionConfig motion = config.motion;
  motion.seed = config.motion_seed.value_or(config.roadway.seed);
  const Trajectory trajectory = rig_trajectory(roadway.route_xy, roadway.closed_route, motion);
  const RigMotion pose_at = rig_motion(roadway.route_xy, roadway.closed_route, motion);
  spdlog::info("sim: {} roadway, {:.0f} m of network, {} cells, {} obstacles; {} frames",
               roadway.summary.section, roadway.summary.network_length_m, roadway.summary.cells,
               roadway.summary.obstacles, trajectory.size());
  const RecordingSummary summary = write_frames(out, roadway.world, trajectory, config, pose_at);
  spdlog::info("sim: {} frames rendered and written in {:.1f} s ({:.1f} frames/s)", summary.frames,
               summary.render_seconds, summary.frames / std::max(summary.render_seconds, 1e-9));
  if (config.occupancy_resolution_m > 0.0) {
    const OccupancyGrid grid = ground_truth_occupancy(roadway.world, config.occupancy_resolution_m);
    write_occupancy_grid(out / "occupancy.mmocc", grid);
    spdlog::info("sim: occupancy {}x{}x{} at {} m", grid.size.x(), grid.size.y(), grid.size.z(),
                 grid.resolution_m);
  }
  nlohmann::json meta = metadata(config, roadway, summary);
  if (config.roadway.feasibility_course) meta["course"] = course_json(roadway);
  // Only when set, so that recordings of synchronized global-shutter cameras stay as before.
  if (config.render.color_readout_s > 0.0) {
    meta["rig"]["color_readout_s"] = config.render.color_readout_s;
  }
  if (config.render.depth_delay_s > 0.0) {
    meta["depth_sensor"]["depth_delay_s"] = config.render.depth_delay_s;
  }
  io::write_text_atomically(out / "metadata.json", meta.dump(2) + "\n");
  return summary;
}

}  // namespace minemap::sim
