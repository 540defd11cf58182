// `minemap map insert|convert|info|export`: the occupancy octree (feasible-domain map).

#include <spdlog/spdlog.h>

#include <chrono>
#include <memory>
#include <sstream>

#include "cli_support.hpp"
#include "commands.hpp"
#include "minemap/core/error.hpp"
#include "minemap/io/pcd.hpp"
#include "minemap/io/ply.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/occupancy/map_file.hpp"
#include "minemap/occupancy/octomap_interop.hpp"
#include "minemap/pipeline/integrate_recording.hpp"

namespace minemap::app {

namespace fs = std::filesystem;
using occupancy::OccupancyConfig;
using occupancy::OccupancyMap;

namespace {

PointCloud read_point_cloud(const fs::path& file) {
  const std::string e = file.extension().string();
  if (e == ".ply") return io::read_ply(file);
  if (e == ".pcd") return io::read_pcd(file);
  throw InputError(at_file(file, "point cloud must end in .ply or .pcd"));
}

Eigen::Vector3d parse_origin(const std::string& text) {
  std::istringstream in(text);
  Eigen::Vector3d origin;
  char comma1 = 0, comma2 = 0;
  in >> origin.x() >> comma1 >> origin.y() >> comma2 >> origin.z();
  if (!in || comma1 != ',' || comma2 != ',' || !(in >> std::ws).eof() || !origin.allFinite()) {
    throw InputError("--origin '" + text + "': expected three finite numbers x,y,z");
  }
  return origin;
}

OccupancyMap read_map(const fs::path& file) { return occupancy::read_map_file(file); }

void write_map(const fs::path& file, const OccupancyMap& map) {
  if (file.extension() == ".bt") {
    occupancy::write_octomap_bt(file, map);
  } else if (file.extension() == ".ot") {
    occupancy::write_octomap_ot(file, map);
  } else {
    occupancy::save_map(file, map);
  }
}

void add_config_options(CLI::App& sub, OccupancyConfig& c) {
  sub.add_option("--resolution", c.resolution_m, "Voxel edge [m]")->capture_default_str();
  sub.add_option("--max-range", c.max_range_m,
                 "Rays beyond this only carve free space [m] (<= 0: unlimited)")
      ->capture_default_str();
  sub.add_option("--prob-hit", c.prob_hit, "Hit probability")->capture_default_str();
  sub.add_option("--prob-miss", c.prob_miss, "Miss probability")->capture_default_str();
  sub.add_option("--clamp-min", c.clamp_min, "Lower clamping probability")->capture_default_str();
  sub.add_option("--clamp-max", c.clamp_max, "Upper clamping probability")->capture_default_str();
  sub.add_option("--free-threshold", c.free_threshold, "Free below this probability")
      ->capture_default_str();
  sub.add_option("--occupied-threshold", c.occupied_threshold, "Occupied from this probability")
      ->capture_default_str();
}

struct InsertOptions {
  std::vector<std::string> clouds, origins;
  std::string map, out;
  OccupancyConfig config;
};

void run_insert(const InsertOptions& o) {
  if (o.clouds.size() != o.origins.size()) {
    throw InputError("every --cloud needs its --origin: got " + std::to_string(o.clouds.size()) +
                     " clouds and " + std::to_string(o.origins.size()) + " origins");
  }
  std::vector<Eigen::Vector3d> origins;
  for (const std::string& text : o.origins) origins.push_back(parse_origin(text));
  OccupancyMap map = o.map.empty() ? OccupancyMap(o.config) : read_map(o.map);
  double seconds = 0.0;
  for (std::size_t i = 0; i < o.clouds.size(); ++i) {
    const PointCloud cloud = read_point_cloud(o.clouds[i]);
    const auto start = std::chrono::steady_clock::now();
    const occupancy::IntegrationStats s = map.integrate_scan(cloud, origins[i]);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    spdlog::info("{}: {} rays ({} beyond range, {} rejected), {} voxels hit, {} missed",
                 o.clouds[i], s.rays, s.rays_beyond_range, s.rays_rejected, s.voxels_hit,
                 s.voxels_missed);
  }
  write_map(o.out, map);
  spdlog::info("inserted {} clouds in {:.3f} s; map {} blocks, {:.2f} MB -> {}", o.clouds.size(),
               seconds, map.block_count(), map.memory_bytes() / 1e6, o.out);
}

struct ConvertOptions {
  std::string input, origin, out;
  bool json = false;
  OccupancyConfig config;
};

void run_convert(const ConvertOptions& o) {
  const PointCloud cloud = read_point_cloud(o.input);
  if (cloud.empty()) throw InputError(at_file(o.input, "the point cloud has no points"));
  const Eigen::Vector3d origin = parse_origin(o.origin);
  OccupancyMap map(o.config);
  const auto start = std::chrono::steady_clock::now();
  const occupancy::IntegrationStats s = map.integrate_scan(cloud, origin);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  write_map(o.out, map);
  const std::size_t cloud_bytes =
      cloud.size() * (sizeof(Eigen::Vector3f) + (cloud.has_colors() ? sizeof(Rgb8) : 0) +
                      (cloud.has_normals() ? sizeof(Eigen::Vector3f) : 0));
  const double percent =
      100.0 * static_cast<double>(map.memory_bytes()) / static_cast<double>(cloud_bytes);
  const double file_percent = 100.0 * static_cast<double>(fs::file_size(o.out)) /
                              static_cast<double>(fs::file_size(o.input));
  spdlog::info(
      "{}: {} points -> {} in {:.3f} s; octree {:.2f} MB = {:.1f} % of the cloud's {:.2f} MB; file "
      "{:.1f} %",
      o.input, cloud.size(), o.out, seconds, map.memory_bytes() / 1e6, percent, cloud_bytes / 1e6,
      file_percent);
  if (o.json) {
    print_json({{"points", cloud.size()},
                {"rays_beyond_range", s.rays_beyond_range},
                {"seconds", seconds},
                {"octree_bytes", map.memory_bytes()},
                {"cloud_bytes", cloud_bytes},
                {"memory_percent", percent},
                {"map_file_bytes", fs::file_size(o.out)},
                {"cloud_file_bytes", fs::file_size(o.input)},
                {"file_percent", file_percent}});
  }
}

nlohmann::json info_json(const OccupancyMap& map) {
  const occupancy::MapStats s = map.stats();
  Eigen::AlignedBox3d bounds;
  for (const occupancy::Leaf& leaf : map.leaves()) {
    const Eigen::Vector3d half = Eigen::Vector3d::Constant(leaf.size_m(map.resolution()) / 2);
    bounds.extend(Eigen::Vector3d(leaf.center(map.resolution()) - half));
    bounds.extend(Eigen::Vector3d(leaf.center(map.resolution()) + half));
  }
  const auto vec = [](const Eigen::Vector3d& v) {
    return nlohmann::json::array({v.x(), v.y(), v.z()});
  };
  nlohmann::json j = {{"resolution_m", map.resolution()},
                      {"blocks", s.blocks},
                      {"dense_children", s.dense_children},
                      {"uniform_children", s.uniform_children},
                      {"leaves", s.leaves},
                      {"free_voxels", s.free_voxels},
                      {"occupied_voxels", s.occupied_voxels},
                      {"uncertain_voxels", s.uncertain_voxels},
                      {"memory_bytes", s.memory_bytes}};
  if (!bounds.isEmpty()) {
    j["bounds_min_m"] = vec(bounds.min());
    j["bounds_max_m"] = vec(bounds.max());
  }
  return j;
}

struct InfoOptions {
  std::string map;
  bool json = false;
};

void run_info(const InfoOptions& o) {
  const nlohmann::json j = info_json(read_map(o.map));
  if (o.json) {
    print_json(j);
    return;
  }
  for (const auto& [key, value] : j.items()) std::cout << key << ": " << value.dump() << "\n";
}

struct ExportOptions {
  std::string map, format, out, state = "occupied";
};

void run_export(const ExportOptions& o) {
  OccupancyMap map = read_map(o.map);
  if (o.format == "bt") {
    occupancy::write_octomap_bt(o.out, map);
  } else if (o.format == "ot") {
    occupancy::write_octomap_ot(o.out, map);
  } else {
    const occupancy::VoxelState only =
        o.state == "free" ? occupancy::VoxelState::kFree : occupancy::VoxelState::kOccupied;
    PointCloud centers;
    for (const occupancy::Leaf& leaf : map.leaves(only)) {
      const int edge = 1 << leaf.level;
      for (int i = 0; i < edge * edge * edge; ++i) {
        const occupancy::VoxelKey k{leaf.min_key.x + i % edge, leaf.min_key.y + (i / edge) % edge,
                                    leaf.min_key.z + i / (edge * edge)};
        centers.points.push_back(occupancy::center_of(k, map.resolution()).cast<float>());
      }
    }
    io::write_ply(o.out, centers);
  }
  spdlog::info("{} -> {} ({})", o.map, o.out, o.format);
}

void add_insert(CLI::App& map, Action& action) {
  auto o = std::make_shared<InsertOptions>();
  CLI::App* s =
      map.add_subcommand("insert", "Insert point clouds (world frame) seen from sensor origins");
  s->add_option("--cloud", o->clouds, "Point cloud (.ply or .pcd), repeatable")->required();
  s->add_option("--origin", o->origins, "Sensor origin x,y,z of the matching --cloud, repeatable")
      ->required();
  s->add_option("--map", o->map, "Map to insert into (default: a new one)");
  s->add_option("--out", o->out, "Output map (.mmap, or .bt/.ot for OctoMap)")->required();
  add_config_options(*s, o->config);
  s->callback([o, &action] { action = [o] { run_insert(*o); }; });
}

void add_convert(CLI::App& map, Action& action) {
  auto o = std::make_shared<ConvertOptions>();
  CLI::App* s = map.add_subcommand(
      "convert", "A dense cloud into the octree, with time and memory against the cloud");
  s->add_option("input", o->input, "Dense cloud (.ply or .pcd)")->required();
  s->add_option("--origin", o->origin, "Sensor origin x,y,z")->required();
  s->add_option("--out", o->out, "Output map (.mmap, or .bt/.ot)")->required();
  s->add_flag("--json", o->json, "Print the figures as JSON");
  add_config_options(*s, o->config);
  s->callback([o, &action] { action = [o] { run_convert(*o); }; });
}

struct IntegrateOptions {
  std::string dataset, camera, trajectory, out, filters = "none";
  std::size_t every = 1;
  OccupancyConfig config;
  bool json = false;
};

void run_integrate(const IntegrateOptions& o) {
  const io::RigConfig rig = recording_rig(o.camera, o.dataset);
  pipeline::IntegrateConfig config;
  config.every = o.every;
  config.occupancy = o.config;
  if (o.filters == "default") config.filters = depth::default_chain();
  const pipeline::IntegrateResult r =
      pipeline::integrate_recording(o.dataset, rig, io::read_tum_trajectory(o.trajectory), config);
  write_map(o.out, r.map);
  const occupancy::MapStats s = r.map.stats();
  const nlohmann::json figures = {{"frames_integrated", r.frames_integrated},
                                  {"frames_without_pose", r.frames_without_pose},
                                  {"integration_seconds", r.integration_seconds},
                                  {"free_voxels", s.free_voxels},
                                  {"occupied_voxels", s.occupied_voxels},
                                  {"memory_bytes", s.memory_bytes},
                                  {"out", o.out}};
  if (o.json) print_json(figures);
  spdlog::info(
      "map integrate: {} frames ({} without a pose) in {:.2f} s: {} free, {} occupied "
      "voxels -> {}",
      r.frames_integrated, r.frames_without_pose, r.integration_seconds, s.free_voxels,
      s.occupied_voxels, o.out);
}

void add_integrate(CLI::App& map, Action& action) {
  auto o = std::make_shared<IntegrateOptions>();
  CLI::App* s = map.add_subcommand(
      "integrate", "Depth frames of a recording with given poses into a map, frame by frame");
  s->add_option("--dataset", o->dataset, "TUM-layout RGB-D folder")->required();
  s->add_option("--trajectory", o->trajectory, "Poses (TUM format, world_from_camera)")->required();
  s->add_option("--out", o->out, "Output map (.mmap, or .bt/.ot for OctoMap)")->required();
  s->add_option("--camera", o->camera, camera_option_help());
  s->add_option("--every", o->every, "Integrate every n-th frame that has a pose")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  s->add_option("--filters", o->filters, "Depth filters: none | default (seed 3.2)")
      ->capture_default_str()
      ->check(CLI::IsMember({"none", "default"}));
  s->add_flag("--json", o->json, "Print the figures as JSON");
  add_config_options(*s, o->config);
  s->callback([o, &action] {
    require_camera(o->camera, o->dataset);
    action = [o] { run_integrate(*o); };
  });
}

}  // namespace

void add_map_command(CLI::App& root, Action& action) {
  CLI::App* map =
      root.add_subcommand("map", "Occupancy octree: insert, convert, integrate, info, export");
  map->require_subcommand(1);
  add_insert(*map, action);
  add_convert(*map, action);
  add_integrate(*map, action);

  auto info = std::make_shared<InfoOptions>();
  CLI::App* i = map->add_subcommand("info", "Size, states and memory of a map (.mmap, .bt or .ot)");
  i->add_option("map", info->map, "Map file")->required();
  i->add_flag("--json", info->json, "Print JSON");
  i->callback([info, &action] { action = [info] { run_info(*info); }; });

  auto exp = std::make_shared<ExportOptions>();
  CLI::App* e =
      map->add_subcommand("export", "Write a map as OctoMap .bt/.ot or voxel centres as .ply");
  e->add_option("map", exp->map, "Map file")->required();
  e->add_option("--format", exp->format, "bt | ot | ply")
      ->required()
      ->check(CLI::IsMember({"bt", "ot", "ply"}));
  e->add_option("--out", exp->out, "Output file")->required();
  e->add_option("--state", exp->state, "Voxels for ply: occupied | free")
      ->capture_default_str()
      ->check(CLI::IsMember({"occupied", "free"}));
  e->callback([exp, &action] { action = [exp] { run_export(*exp); }; });
}

}  // namespace minemap::app
