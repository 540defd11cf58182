// `minemap demo`: runs every stage that exists on generated data and writes a
// report; names the stages that do not exist yet.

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
#include "minemap/report/figure.hpp"

namespace minemap::app {

namespace fs = std::filesystem;

namespace {

struct DemoOptions {
  std::string out = "demo-output";
  int frames = 60;
  unsigned seed = 7;
};

// A box-section roadway along +x (4.5 m wide, 3.5 m high, floor at z = 0) seen
// by a forward-looking camera: depth by ray-plane intersection.
cv::Mat render_box_roadway(const PinholeCamera& camera, const Rigid3d& world_from_camera) {
  constexpr double kHalfWidth = 2.25, kHeight = 3.5;
  cv::Mat depth(camera.height, camera.width, CV_32FC1, cv::Scalar(0.0f));
  const Eigen::Matrix3d rotation = world_from_camera.rotation_matrix();
  const Eigen::Vector3d origin = world_from_camera.translation();
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d ray_camera = camera.ray(Eigen::Vector2d(u, v));
      const Eigen::Vector3d d = rotation * ray_camera;
      double t = INFINITY;
      if (d.y() > 1e-9) t = std::min(t, (kHalfWidth - origin.y()) / d.y());
      if (d.y() < -1e-9) t = std::min(t, (-kHalfWidth - origin.y()) / d.y());
      if (d.z() > 1e-9) t = std::min(t, (kHeight - origin.z()) / d.z());
      if (d.z() < -1e-9) t = std::min(t, -origin.z() / d.z());
      if (t < 8.0) depth.at<float>(v, u) = static_cast<float>(t);  // t scales a ray with z = 1
    }
  }
  return depth;
}

Trajectory demo_trajectory(int frames) {
  // Camera z forward along world +x, camera x to world -y, camera y down.
  Eigen::Matrix3d world_from_optical;
  world_from_optical << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Trajectory trajectory;
  for (int i = 0; i < frames; ++i) {
    const double t = i / 30.0;
    const double yaw = 0.05 * std::sin(2.0 * t);
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())) *
        Eigen::Quaterniond(world_from_optical);
    trajectory.push_back({t, Rigid3d(q, Eigen::Vector3d(1.0 * t, 0.3 * std::sin(t), 1.5))});
  }
  return trajectory;
}

void run_demo(const DemoOptions& o) {
  const fs::path out = o.out;
  io::ensure_directory(out);
  spdlog::info("minemap demo -> {}", out.string());

  PinholeCamera camera{640, 480, 380.0, 380.0, 319.5, 239.5, {}};
  const Trajectory groundtruth = demo_trajectory(o.frames);
  io::write_tum_trajectory(out / "groundtruth.txt", groundtruth);

  // Stage: dense point cloud (seed Algorithm 1) from generated depth, fused with ground truth.
  const cloud::RayGrid rays(camera);
  PointCloud fused;
  for (std::size_t i = 0; i < groundtruth.size(); i += 5) {
    const cv::Mat depth = render_box_roadway(camera, groundtruth[i].world_from_camera);
    fused.append(transformed(cloud::backproject(depth, rays, {0.1f, 8.0f, 2}),
                             groundtruth[i].world_from_camera));
  }
  const PointCloud downsampled = cloud::voxel_downsample(fused, 0.05);
  io::write_ply(out / "dense_cloud.ply", downsampled);
  spdlog::info("cloud: {} points fused, {} after 0.05 m voxel filter", fused.size(),
               downsampled.size());

  // Stage: trajectory evaluation of a perturbed estimate (a stand-in until SLAM exists).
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

  const std::vector<std::string> missing = {
      "calib (ChArUco calibration)", "depth (stereo + filters)", "sim (mine roadway simulator)",
      "slam (RGB-D SLAM)",           "occupancy (octree map)",   "feasible (vehicle queries)"};
  const nlohmann::json report = {
      {"stages_run", {"cloud", "eval"}},
      {"stages_missing", missing},
      {"cloud", {{"fused_points", fused.size()}, {"voxel_points", downsampled.size()}}},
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
