// `minemap demo`: runs every stage on a simulated mine roadway and writes a report.

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <memory>

#include "cli_support.hpp"
#include "commands.hpp"
#include "minemap/cloud/ray_grid.hpp"
#include "minemap/cloud/voxel_filter.hpp"
#include "minemap/core/error.hpp"
#include "minemap/depth/filters.hpp"
#include "minemap/eval/map_metrics.hpp"
#include "minemap/eval/trajectory_metrics.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/ply.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/occupancy/map_file.hpp"
#include "minemap/occupancy/octomap_interop.hpp"
#include "minemap/pipeline/feasible_stage.hpp"
#include "minemap/sim/recording.hpp"
#include "minemap/slam/system.hpp"

namespace minemap::app {

namespace fs = std::filesystem;

namespace {

struct DemoOptions {
  std::string out = "demo-output";
  int frames = 150;
  unsigned seed = 7;
};

// Stage: a short simulated roadway recording with exact ground truth.
sim::RecordingConfig demo_recording(const DemoOptions& o) {
  sim::RecordingConfig config;
  config.preset = "demo";
  config.roadway.seed = o.seed;
  config.roadway.length_m = 16.0;
  config.render.seed = o.seed;
  config.render.dust_density = 0.0;
  config.motion.seed = o.seed;
  config.motion.max_frames = o.frames;
  config.occupancy_resolution_m = 0.1;
  return config;
}

// The demo's vehicle: the small inspection robot of config/vehicles/inspection-robot.yaml,
// which fits the short demo roadway (a shuttle car is longer than what the camera sees).
io::VehicleConfig demo_vehicle() {
  io::VehicleConfig v;
  v.name = "inspection-robot";
  v.length_m = 1.8;
  v.width_m = 1.2;
  v.height_m = 1.4;
  v.margin_m = 0.15;
  v.ground_clearance_m = 0.25;
  v.max_slope_deg = 20.0;
  v.max_step_m = 0.25;
  v.min_turning_radius_m = 0.0;
  return v;
}

// Stages: depth filtering, the dense point cloud (seed Algorithm 1) and the
// occupancy octree (the feasible domain), built from the ground-truth poses and
// scored against the simulated world's surfaces.
nlohmann::json map_recording(const fs::path& recording, const Trajectory& poses,
                             const sim::World& world, const fs::path& out) {
  const io::TumDataset dataset = io::TumDataset::open(recording);
  const io::RigConfig rig = io::read_rig_config(recording / "camera.yaml");
  const cloud::RayGrid rays(rig.depth_camera);
  depth::DepthFilterChain filters(depth::default_chain());
  occupancy::OccupancyMap map;
  PointCloud fused;
  const auto start = std::chrono::steady_clock::now();
  double map_seconds = 0.0;
  for (std::size_t i = 0; i < dataset.size(); i += 3) {
    const io::RgbdFrame frame = dataset.load(i);
    const auto pose = pose_at(poses, frame.timestamp_s, 0.02);
    if (!pose) continue;
    const cv::Mat depth_m = filters.apply(frame.depth_m);
    fused.append(
        transformed(cloud::backproject_colored(depth_m, frame.rgb, rays, {0.1f, 6.0f, 2}), *pose));
    const auto map_start = std::chrono::steady_clock::now();
    map.integrate_depth(depth_m, rays, *pose);
    map_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - map_start).count();
  }
  const PointCloud downsampled = cloud::voxel_downsample(fused, 0.05);
  io::write_ply(out / "dense_cloud.ply", downsampled);
  double sum = 0.0;
  for (const Eigen::Vector3f& p : downsampled.points) {
    sum += std::abs(world.distance(p.cast<double>()));
  }
  const double accuracy = downsampled.empty() ? 0.0 : sum / static_cast<double>(downsampled.size());
  spdlog::info(
      "cloud: {} points fused, {} after 0.05 m voxel filter, mean distance to the true "
      "surface {:.4f} m",
      fused.size(), downsampled.size(), accuracy);

  occupancy::save_map(out / "map.mmap", map);
  occupancy::write_octomap_bt(out / "map.bt", map);
  const occupancy::MapStats stats = map.stats();
  const eval::OccupancyScore score =
      eval::score_occupancy(map, [&](const Eigen::Vector3d& p) { return world.distance(p); });
  spdlog::info(
      "map: {} free and {} occupied voxels at {} m, {:.1f} MB, {:.2f} s; free voxels "
      "inside rock: {} ({:.4f} %), phantom obstacles {:.2f} %",
      stats.free_voxels, stats.occupied_voxels, map.resolution(), stats.memory_bytes / 1e6,
      map_seconds, score.free_in_solid, 100.0 * score.free_in_solid_fraction(),
      100.0 * score.phantom_fraction());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return {{"cloud",
           {{"fused_points", fused.size()},
            {"voxel_points", downsampled.size()},
            {"mean_surface_distance_m", accuracy}}},
          {"map",
           {{"resolution_m", map.resolution()},
            {"free_voxels", stats.free_voxels},
            {"occupied_voxels", stats.occupied_voxels},
            {"memory_bytes", stats.memory_bytes},
            {"integration_seconds", map_seconds},
            {"free_in_solid", score.free_in_solid},
            {"free_on_surface", score.free_on_surface},
            {"phantom_occupied", score.occupied_in_free_space},
            {"free_in_solid_fraction", score.free_in_solid_fraction()}}},
          {"seconds", seconds}};
}

// Stage: our RGB-D SLAM over every frame. Its world frame is the first camera's;
// the machine's known start pose puts it into the roadway's frame (no fitting).
Trajectory run_slam(const fs::path& recording, const Trajectory& groundtruth, const fs::path& out,
                    nlohmann::json& report) {
  const io::TumDataset dataset = io::TumDataset::open(recording);
  const io::RigConfig rig = io::read_rig_config(recording / "camera.yaml");
  slam::SlamSystem system(rig.color_camera(), slam::SlamConfig{});
  std::size_t lost = 0;
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    lost += system.process(dataset.load(i)).state == slam::TrackingState::kLost;
  }
  Trajectory estimate = system.trajectory();
  if (estimate.empty()) throw InputError("slam: no frame was tracked in the demo recording");
  const auto start = pose_at(groundtruth, estimate.front().timestamp_s, 0.02);
  const Rigid3d world_from_slam =
      (start ? *start : Rigid3d()) * estimate.front().world_from_camera.inverse();
  for (StampedPose& p : estimate) p.world_from_camera = world_from_slam * p.world_from_camera;
  io::write_tum_trajectory(out / "slam_trajectory.txt", estimate);

  const eval::PoseErrorResult ape = eval::compute_ape(
      groundtruth, estimate, {{}, eval::Alignment::kSe3, -1, eval::PoseRelation::kTranslation});
  const eval::PoseErrorResult start_aligned = eval::compute_ape(
      groundtruth, estimate, {{}, eval::Alignment::kNone, -1, eval::PoseRelation::kTranslation});
  spdlog::info(
      "slam: {} of {} frames tracked, {} keyframes; APE rmse {:.4f} m (SE(3) aligned), "
      "{:.4f} m from the start pose alone",
      estimate.size(), dataset.size(), system.keyframe_trajectory().size(), ape.statistics.rmse,
      start_aligned.statistics.rmse);
  report = {{"frames", dataset.size()},
            {"tracked", estimate.size()},
            {"lost_reports", lost},
            {"keyframes", system.keyframe_trajectory().size()},
            {"ape_se3",
             {{"rmse", ape.statistics.rmse},
              {"mean", ape.statistics.mean},
              {"median", ape.statistics.median},
              {"std", ape.statistics.std},
              {"pairs", ape.statistics.pairs}}},
            {"ape_from_start_pose_rmse", start_aligned.statistics.rmse}};
  return estimate;
}

void run_demo(const DemoOptions& o) {
  const fs::path out = o.out;
  io::ensure_directory(out);
  spdlog::info("minemap demo -> {}", out.string());

  const sim::RecordingConfig config = demo_recording(o);
  sim::prepare_output_folder(out / "sim", true);
  const sim::RecordingSummary recording = sim::write_recording(out / "sim", config);
  const sim::Roadway roadway = sim::generate_roadway(config.roadway);
  const Trajectory groundtruth = io::read_tum_trajectory(out / "sim" / "groundtruth.txt");

  nlohmann::json slam_report;
  const Trajectory estimate = run_slam(out / "sim", groundtruth, out, slam_report);
  const nlohmann::json mapping = map_recording(out / "sim", estimate, roadway.world, out);
  const nlohmann::json feasible = pipeline::run_feasible_stage(
      occupancy::load_map(out / "map.mmap"), roadway.world, groundtruth,
      {demo_vehicle(), {}, 2}, out / "feasible");

  const nlohmann::json report = {
      {"stages_run", {"sim", "slam", "eval", "depth filters", "cloud", "occupancy", "feasible"}},
      {"stages_missing", nlohmann::json::array()},
      {"sim",
       {{"folder", (out / "sim").string()},
        {"frames", recording.frames},
        {"path_length_m", recording.path_length_m},
        {"render_seconds", recording.render_seconds}}},
      {"slam", slam_report},
      {"cloud", mapping["cloud"]},
      {"map", mapping["map"]},
      {"feasible", feasible},
      {"false_feasible", feasible["false_feasible"]},
      {"feasible_recall", feasible["feasible_recall"]}};
  io::write_text_atomically(out / "report.json", report.dump(2) + "\n");
  spdlog::info("report: {}", (out / "report.json").string());
}

}  // namespace

void add_demo_command(CLI::App& root, Action& action) {
  auto options = std::make_shared<DemoOptions>();
  CLI::App* demo =
      root.add_subcommand("demo", "Run the pipeline on generated data and write a report");
  demo->add_option("--out", options->out, "Output folder")->capture_default_str();
  demo->add_option("--frames", options->frames, "Frames to generate")
      ->capture_default_str()
      ->check(CLI::Range(10, 10000));
  demo->add_option("--seed", options->seed, "Random seed")->capture_default_str();
  demo->callback([options, &action] { action = [options] { run_demo(*options); }; });
}

}  // namespace minemap::app
