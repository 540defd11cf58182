// Writes seed corpora for the harnesses with the library's own writers:
// make_seeds <folder> creates <folder>/<harness>/ with a few small valid files each.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "minemap/feasible/distance_field.hpp"
#include "minemap/feasible/esdf_file.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/pcd.hpp"
#include "minemap/io/ply.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/io/vehicle_config.hpp"
#include "minemap/occupancy/map_file.hpp"
#include "minemap/occupancy/octomap_interop.hpp"
#include "minemap/sim/occupancy_grid.hpp"
#include "minemap/slam/map_file.hpp"

namespace fs = std::filesystem;
using namespace minemap;

namespace {

PointCloud small_cloud(bool colors, bool normals) {
  PointCloud cloud;
  for (int i = 0; i < 6; ++i) {
    cloud.points.emplace_back(0.1f * static_cast<float>(i), -0.5f,
                              1.0f + 0.25f * static_cast<float>(i));
    if (colors) cloud.colors.push_back({static_cast<unsigned char>(40 * i), 7, 200});
    if (normals) cloud.normals.emplace_back(0.0f, 0.0f, 1.0f);
  }
  return cloud;
}

occupancy::OccupancyMap small_map() {
  occupancy::OccupancyMap map;
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 20; ++i) points.emplace_back(0.05f * static_cast<float>(i), 0.3f, 1.0f);
  map.integrate_scan(points, Eigen::Vector3d::Zero());
  return map;
}

std::string read_all(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// Seeds whose first byte picks YAML (even) or JSON (odd), as the config harnesses expect.
void prefixed(const fs::path& written, char selector, const fs::path& seed) {
  std::ofstream(seed, std::ios::binary) << selector << read_all(written);
  fs::remove(written);
}

void point_clouds(const fs::path& out) {
  io::write_ply(out / "ply/binary.ply", small_cloud(true, true));
  io::write_ply(out / "ply/ascii.ply", small_cloud(true, false), io::PlyFormat::kAscii);
  io::write_ply(out / "ply/xyz.ply", small_cloud(false, false));
  io::write_pcd(out / "pcd/ascii.pcd", small_cloud(true, false), io::PcdFormat::kAscii);
  io::write_pcd(out / "pcd/binary.pcd", small_cloud(false, true), io::PcdFormat::kBinary);
  io::write_pcd(out / "pcd/compressed.pcd", small_cloud(true, true),
                io::PcdFormat::kBinaryCompressed);
}

void configs(const fs::path& out) {
  io::RigConfig rig = io::tum_freiburg1_rig();
  io::write_rig_config(out / "rig_config/fr1.yaml", rig);
  prefixed(out / "rig_config/fr1.yaml", '\0', out / "rig_config/fr1-yaml");
  rig.rgb_camera = rig.depth_camera;
  rig.stereo = io::StereoPair{rig.depth_camera, rig.depth_camera,
                              Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.1, 0, 0))};
  io::write_rig_config(out / "rig_config/full.json", rig);
  prefixed(out / "rig_config/full.json", '\1', out / "rig_config/full-json");
  io::VehicleConfig vehicle;
  vehicle.length_m = 2.0;
  vehicle.width_m = 1.2;
  vehicle.height_m = 1.5;
  vehicle.margin_m = 0.1;
  vehicle.ground_clearance_m = 0.2;
  vehicle.max_slope_deg = 20.0;
  vehicle.max_step_m = 0.15;
  io::write_vehicle_config(out / "vehicle_config/v.yaml", vehicle);
  prefixed(out / "vehicle_config/v.yaml", '\0', out / "vehicle_config/v-yaml");
  io::write_vehicle_config(out / "vehicle_config/v.json", vehicle);
  prefixed(out / "vehicle_config/v.json", '\1', out / "vehicle_config/v-json");
}

void maps(const fs::path& out) {
  const occupancy::OccupancyMap map = small_map();
  occupancy::save_map(out / "map_file/small.mmap", map);
  occupancy::save_map(out / "map_file/empty.mmap", occupancy::OccupancyMap{});
  occupancy::write_octomap_bt(out / "octomap/small.bt", map);
  occupancy::write_octomap_ot(out / "octomap/small.ot", map);
  feasible::save_distance_field(out / "esdf_file/small.esdf", feasible::DistanceField(map));
  sim::OccupancyGrid grid;
  grid.size = Eigen::Vector3i(4, 3, 2);
  grid.states.assign(24, sim::VoxelState::kFree);
  grid.states[5] = grid.states[6] = sim::VoxelState::kOccupied;
  sim::write_occupancy_grid(out / "occupancy_grid/small.mmocc", grid);
}

void trajectories(const fs::path& out) {
  Trajectory trajectory;
  for (int i = 0; i < 5; ++i) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitZ()));
    trajectory.push_back({1305031102.0 + 0.033 * i, Rigid3d(q, Eigen::Vector3d(0.1 * i, 0, 1))});
  }
  io::write_tum_trajectory(out / "tum_trajectory/written.txt", trajectory);
}

// A frame without an image: 40 features on a grid, with depth, over three octaves.
slam::Frame synthetic_frame(std::size_t index, double shift_px) {
  slam::Frame frame;
  frame.index = index;
  frame.timestamp_s = 0.1 * static_cast<double>(index);
  for (int i = 0; i < 40; ++i) {
    slam::Feature f;
    f.pixel = {20.0 + 14.0 * (i % 8) + shift_px, 20.0 + 20.0 * (i / 8)};
    f.octave = i % 3;
    f.depth_m = 1.0 + 0.05 * i;
    f.u_right = f.pixel.x() - 40.0 / f.depth_m;
    frame.features.push_back(f);
    const std::uint64_t bits = 0x9e3779b97f4a7c15ull * static_cast<std::uint64_t>(i + 1);
    frame.descriptors.push_back({bits, bits >> 7, ~bits, static_cast<std::uint64_t>(i)});
  }
  return frame;
}

// SLAM map files: two keyframes sharing 30 points, untrained and trained index, a tracker
// with and without a last frame.
void slam_maps(const fs::path& out) {
  slam::MapStore map;
  const slam::KeyFrameId a = map.add_keyframe(synthetic_frame(0, 0.0), Rigid3d());
  map.update_connections(a);
  const slam::KeyFrameId b =
      map.add_keyframe(synthetic_frame(1, 3.0),
                       Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.05, 0, 0)));
  for (int i = 0; i < 30; ++i) {
    const slam::MapPointId p =
        map.add_map_point(Eigen::Vector3d(0.01 * i, 0.02 * i, 1.0 + 0.05 * i), a);
    map.add_observation(p, a, i);
    map.add_observation(p, b, i);
    map.update_point_statistics(p);
  }
  map.update_connections(b);
  slam::SlamState state;
  state.sensor = {io::tum_freiburg1_rig().color_camera(), 8, 1.2};
  state.map = map.state();
  for (std::size_t i = 0; i < 2; ++i) {
    slam::FrameReport report;
    report.index = i;
    report.timestamp_s = 0.1 * static_cast<double>(i);
    report.state = slam::TrackingState::kTracked;
    report.new_keyframe = static_cast<slam::KeyFrameId>(i);
    state.reports.push_back(report);
    state.anchors.push_back({report.timestamp_s, report.new_keyframe, Rigid3d()});
  }
  slam::write_slam_file(out / "slam_map/untrained.slam", state);
  slam::KeyframeIndexConfig config;
  config.vocabulary.branching = 3;
  config.vocabulary.depth = 2;
  slam::KeyframeIndex index(config);
  index.train({{a, &map.keyframe(a).frame.descriptors}, {b, &map.keyframe(b).frame.descriptors}});
  state.index = index.state();
  state.tracker.last = slam::Tracker::LastFrame{
      map.keyframe(b).frame, map.keyframe(b).camera_from_world, map.keyframe(b).points};
  state.tracker.velocity = Rigid3d();
  state.tracker.reference_keyframe = b;
  state.mapper.recent_points = {3, 4, 5};
  slam::write_slam_file(out / "slam_map/trained.slam", state);
}

// Small PNGs of each kind the fast decoder takes (and one it leaves to OpenCV), behind the
// harness's flag byte (0 colour, 1 grey, 2 unchanged).
void images(const fs::path& out) {
  const auto write = [&](const std::string& name, char flag, const cv::Mat& image) {
    std::vector<unsigned char> bytes;
    cv::imencode(".png", image, bytes);
    std::ofstream file(out / "png" / name, std::ios::binary);
    file << flag;
    file.write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
  };
  cv::Mat rgb(5, 7, CV_8UC3), grey(4, 3, CV_8UC1), deep(6, 5, CV_16UC1), rgba(3, 3, CV_8UC4);
  cv::randu(rgb, 0, 255);
  cv::randu(grey, 0, 255);
  cv::randu(deep, 0, 65535);
  cv::randu(rgba, 0, 255);
  write("rgb", 0, rgb);
  write("grey", 1, grey);
  write("deep", 2, deep);
  write("rgb_unchanged", 2, rgb);
  write("rgba", 2, rgba);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_seeds <folder>\n";
    return 2;
  }
  const fs::path out = argv[1];
  for (const char* harness :
       {"ply", "pcd", "rig_config", "vehicle_config", "map_file", "octomap", "esdf_file",
        "occupancy_grid", "tum_trajectory", "tum_list", "slam_map", "png"}) {
    fs::create_directories(out / harness);
  }
  try {
    point_clouds(out);
    configs(out);
    maps(out);
    trajectories(out);
    slam_maps(out);
    images(out);
  } catch (const std::exception& e) {
    std::cerr << "make_seeds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
