// `minemap demo`: runs every stage that exists on a simulated mine roadway and
// writes a report; names the stages that do not exist yet.

#include <spdlog/spdlog.h>

#include <cmath>
#include <memory>
#include <random>

#include "cli_support.hpp"
#include "commands.hpp"
#include "minemap/cloud/ray_grid.hpp"
#include "minemap/cloud/voxel_filter.hpp"
#include "minemap/eval/trajectory_metrics.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/ply.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/sim/recording.hpp"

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
  config.render.dust_density = 0.1;
  config.motion.seed = o.seed;
  config.motion.max_frames = o.frames;
  config.occupancy_resolution_m = 0.1;
  return config;
}

// Stage: dense point cloud (seed Algorithm 1) fused with the ground-truth poses,
// scored against the simulated world's surfaces.
nlohmann::json fuse_cloud(const fs::path& recording, const sim::World& world, const fs::path& out) {
  const io::TumDataset dataset = io::TumDataset::open(recording);
  const io::RigConfig rig = io::read_rig_config(recording / "camera.yaml");
  const cloud::RayGrid rays(rig.depth_camera);
  PointCloud fused;
  for (std::size_t i = 0; i < dataset.size(); i += 5) {
    const io::RgbdFrame frame = dataset.load(i);
    const auto pose = pose_at(*dataset.groundtruth(), frame.timestamp_s, 0.02);
    if (!pose) continue;
    fused.append(transformed(
        cloud::backproject_colored(frame.depth_m, frame.rgb, rays, {0.1f, 6.0f, 2}), *pose));
  }
  const PointCloud downsampled = cloud::voxel_downsample(fused, 0.05);
  io::write_ply(out / "dense_cloud.ply", downsampled);
  double sum = 0.0;
  for (const Eigen::Vector3f& p : downsampled.points)
    sum += std::abs(world.distance(p.cast<double>()));
  const double accuracy = downsampled.empty() ? 0.0 : sum / static_cast<double>(downsampled.size());
  spdlog::info(
      "cloud: {} points fused, {} after 0.05 m voxel filter, mean distance to the true "
      "surface {:.4f} m",
      fused.size(), downsampled.size(), accuracy);
  return {{"fused_points", fused.size()},
          {"voxel_points", downsampled.size()},
          {"mean_surface_distance_m", accuracy}};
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
  io::write_tum_trajectory(out / "groundtruth.txt", groundtruth);

  const nlohmann::json cloud_report = fuse_cloud(out / "sim", roadway.world, out);

  // Stage: trajectory evaluation of a perturbed estimate (a stand-in until SLAM is wired in).
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> noise(0.0, 0.01);
  Trajectory estimate = groundtruth;
  for (StampedPose& p : estimate) {
    p.world_from_camera = Rigid3d(
        p.world_from_camera.rotation(),
        p.world_from_camera.translation() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  io::write_tum_trajectory(out / "estimate_perturbed.txt", estimate);
  const eval::PoseErrorResult ape = eval::compute_ape(
      groundtruth, estimate, {{}, eval::Alignment::kSe3, -1, eval::PoseRelation::kTranslation});
  spdlog::info("eval: APE rmse {:.4f} m over {} poses (1 cm noise added)", ape.statistics.rmse,
               ape.statistics.pairs);

  const std::vector<std::string> missing = {"calib (ChArUco calibration)",
                                            "depth (stereo + filters)", "slam (RGB-D SLAM)",
                                            "occupancy (octree map)", "feasible (vehicle queries)"};
  const nlohmann::json report = {{"stages_run", {"sim", "cloud", "eval"}},
                                 {"stages_missing", missing},
                                 {"sim",
                                  {{"folder", (out / "sim").string()},
                                   {"frames", recording.frames},
                                   {"path_length_m", recording.path_length_m},
                                   {"render_seconds", recording.render_seconds}}},
                                 {"cloud", cloud_report},
                                 {"ape",
                                  {{"rmse", ape.statistics.rmse},
                                   {"mean", ape.statistics.mean},
                                   {"pairs", ape.statistics.pairs}}}};
  io::write_text_atomically(out / "report.json", report.dump(2) + "\n");
  for (const std::string& stage : missing) spdlog::warn("stage not implemented yet: {}", stage);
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
