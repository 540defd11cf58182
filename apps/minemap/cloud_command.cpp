// `minemap cloud fuse|convert`: dense point clouds from RGB-D frames and poses.

#include <spdlog/spdlog.h>

#include <chrono>
#include <memory>

#include "cli_support.hpp"
#include "commands.hpp"
#include "minemap/cloud/outlier_filter.hpp"
#include "minemap/cloud/ray_grid.hpp"
#include "minemap/cloud/rgb_alignment.hpp"
#include "minemap/cloud/voxel_filter.hpp"
#include "minemap/core/error.hpp"
#include "minemap/io/pcd.hpp"
#include "minemap/io/ply.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/io/tum_dataset.hpp"

namespace minemap::app {

namespace fs = std::filesystem;

namespace {

PointCloud read_cloud(const fs::path& file) {
  const std::string e = file.extension().string();
  if (e == ".ply") return io::read_ply(file);
  if (e == ".pcd") return io::read_pcd(file);
  throw InputError(at_file(file, "point cloud must end in .ply or .pcd"));
}

void write_cloud(const fs::path& file, const PointCloud& cloud, bool ascii) {
  const std::string e = file.extension().string();
  if (e == ".ply") {
    io::write_ply(file, cloud, ascii ? io::PlyFormat::kAscii : io::PlyFormat::kBinaryLittleEndian);
  } else if (e == ".pcd") {
    io::write_pcd(file, cloud, ascii ? io::PcdFormat::kAscii : io::PcdFormat::kBinary);
  } else {
    throw InputError(at_file(file, "point cloud must end in .ply or .pcd"));
  }
}

struct FilterOptions {
  double voxel_m = 0.0;
  int outlier_neighbors = 0;
  double outlier_std = 2.0;
  bool ascii = false;
};

PointCloud apply_filters(PointCloud cloud, const FilterOptions& f) {
  if (f.voxel_m > 0.0) cloud = cloud::voxel_downsample(cloud, f.voxel_m);
  if (f.outlier_neighbors > 0) {
    cloud = cloud::remove_statistical_outliers(cloud, {f.outlier_neighbors, f.outlier_std});
  }
  return cloud;
}

void add_filter_options(CLI::App& sub, FilterOptions& f) {
  sub.add_option("--voxel", f.voxel_m, "Voxel-grid downsampling size [m] (0: off)")
      ->check(CLI::NonNegativeNumber);
  sub.add_option("--outlier-neighbors", f.outlier_neighbors,
                 "Statistical outlier removal: k (0: off)")
      ->check(CLI::NonNegativeNumber);
  sub.add_option("--outlier-std", f.outlier_std, "Statistical outlier removal: std ratio")
      ->capture_default_str();
  sub.add_flag("--ascii", f.ascii, "Write ASCII instead of binary");
}

struct FuseOptions {
  std::string dataset, camera, trajectory, out;
  int every = 1, stride = 1;
  float min_depth_m = 0.1f, max_depth_m = 5.0f;
  double max_gap_s = 0.05;
  FilterOptions filters;
};

void run_fuse(const FuseOptions& o) {
  const io::RigConfig rig = recording_rig(o.camera, o.dataset);
  const io::TumDataset dataset = io::TumDataset::open(o.dataset, {0.02, rig.depth_scale});
  const Trajectory trajectory = o.trajectory.empty() ? dataset.groundtruth().value_or(Trajectory{})
                                                     : io::read_tum_trajectory(o.trajectory);
  if (trajectory.empty()) {
    throw InputError(
        at_file(o.dataset, "no --trajectory given and the dataset has no groundtruth.txt"));
  }
  const cloud::BackprojectionConfig config{o.min_depth_m, o.max_depth_m, o.stride};
  const cloud::RgbAlignment alignment{cloud::RayGrid(rig.depth_camera), rig.color_camera(),
                                      rig.rgb_from_depth};
  PointCloud fused;
  std::size_t used = 0;
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < dataset.size(); i += static_cast<std::size_t>(o.every)) {
    const std::optional<Rigid3d> world_from_camera =
        pose_at(trajectory, dataset.timestamp(i), o.max_gap_s);
    if (!world_from_camera) continue;
    const io::RgbdFrame frame = dataset.load(i);
    PointCloud points =
        rig.rgb_camera
            ? cloud::colorize_from_rgb(frame.depth_m, frame.rgb, alignment, config)
            : cloud::backproject_colored(frame.depth_m, frame.rgb, alignment.depth_rays, config);
    fused.append(transformed(points, *world_from_camera));
    if (o.filters.voxel_m > 0.0 && fused.size() > 20'000'000)
      fused = cloud::voxel_downsample(fused, o.filters.voxel_m);
    ++used;
  }
  if (used == 0) throw InputError(at_file(o.dataset, "no frame has a pose in the trajectory"));
  const std::size_t raw = fused.size();
  fused = apply_filters(std::move(fused), o.filters);
  write_cloud(o.out, fused, o.filters.ascii);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  spdlog::info("fused {} of {} frames: {} points, {} after filters, {:.2f} s -> {}", used,
               dataset.size(), raw, fused.size(), seconds, o.out);
}

struct ConvertOptions {
  std::string input, out;
  FilterOptions filters;
};

void run_convert(const ConvertOptions& o) {
  const PointCloud cloud = read_cloud(o.input);
  const PointCloud filtered = apply_filters(cloud, o.filters);
  write_cloud(o.out, filtered, o.filters.ascii);
  spdlog::info("{}: {} points -> {}: {} points", o.input, cloud.size(), o.out, filtered.size());
}

}  // namespace

void add_cloud_command(CLI::App& root, Action& action) {
  CLI::App* cloud =
      root.add_subcommand("cloud", "Dense point clouds: fuse RGB-D frames, convert, filter");
  cloud->require_subcommand(1);

  auto fuse = std::make_shared<FuseOptions>();
  CLI::App* f =
      cloud->add_subcommand("fuse", "Back-project every frame of a TUM dataset with its pose");
  f->add_option("--dataset", fuse->dataset, "TUM RGB-D folder")->required();
  f->add_option("--camera", fuse->camera, camera_option_help());
  f->add_option("--trajectory", fuse->trajectory,
                "Poses, TUM format (default: the dataset's groundtruth.txt)");
  f->add_option("--out", fuse->out, "Output cloud (.ply or .pcd)")->required();
  f->add_option("--every", fuse->every, "Use every N-th frame")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  f->add_option("--stride", fuse->stride, "Use every N-th pixel")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  f->add_option("--min-depth", fuse->min_depth_m, "Minimum depth [m]")->capture_default_str();
  f->add_option("--max-depth", fuse->max_depth_m, "Maximum depth [m]")->capture_default_str();
  add_filter_options(*f, fuse->filters);
  f->callback([fuse, &action] {
    require_camera(fuse->camera, fuse->dataset);
    action = [fuse] { run_fuse(*fuse); };
  });

  auto convert = std::make_shared<ConvertOptions>();
  CLI::App* c =
      cloud->add_subcommand("convert", "Convert between PLY and PCD, optionally filtering");
  c->add_option("input", convert->input, "Input cloud (.ply or .pcd)")->required();
  c->add_option("output", convert->out, "Output cloud (.ply or .pcd)")->required();
  add_filter_options(*c, convert->filters);
  c->callback([convert, &action] { action = [convert] { run_convert(*convert); }; });
}

}  // namespace minemap::app
