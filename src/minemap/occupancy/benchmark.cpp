#include "minemap/occupancy/benchmark.hpp"

#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

#include "minemap/cloud/voxel_filter.hpp"
#include "minemap/occupancy/map_file.hpp"

namespace minemap::occupancy {

double ArchedTunnel::distance(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
  double t = std::numeric_limits<double>::infinity();
  if (d.z() < 0.0) t = std::min(t, -o.z() / d.z());
  if (d.y() != 0.0) {
    const double tw = ((d.y() > 0.0 ? half_width_m : -half_width_m) - o.y()) / d.y();
    if (o.z() + tw * d.z() <= wall_height_m) t = std::min(t, tw);
  }
  // Roof: y^2 + (z - wall_height)^2 = half_width^2, the exit root from inside.
  const double a = d.y() * d.y() + d.z() * d.z();
  if (a > 0.0) {
    const double oz = o.z() - wall_height_m;
    const double b = o.y() * d.y() + oz * d.z();
    const double c = o.y() * o.y() + oz * oz - half_width_m * half_width_m;
    const double tr = (-b + std::sqrt(b * b - a * c)) / a;
    if (o.z() + tr * d.z() >= wall_height_m) t = std::min(t, tr);
  }
  return t;
}

PinholeCamera roadway_camera(int width, int height) {
  const double scale = width / 640.0;
  return {width, height, 525.0 * scale, 525.0 * scale, (width - 1) / 2.0, (height - 1) / 2.0, {}};
}

Rigid3d roadway_pose(double x_m) {
  Eigen::Matrix3d base;  // camera z to world x, camera x to -y, camera y to -z
  base << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const double yaw = 0.15 * std::sin(0.37 * x_m);
  const Eigen::Matrix3d turn = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(10.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()))
                                   .toRotationMatrix();
  return Rigid3d(Eigen::Quaterniond(turn * base),
                 Eigen::Vector3d(x_m, 0.4 * std::sin(0.21 * x_m), 1.6));
}

cv::Mat render_roadway_depth(const ArchedTunnel& tunnel, const cloud::RayGrid& rays,
                             const Rigid3d& world_from_camera) {
  cv::Mat depth(rays.height(), rays.width(), CV_32FC1);
  const Eigen::Matrix3d rotation = world_from_camera.rotation_matrix();
  for (int v = 0; v < rays.height(); ++v) {
    float* row = depth.ptr<float>(v);
    for (int u = 0; u < rays.width(); ++u) {
      const Eigen::Vector2f& r = rays.ray(u, v);
      row[u] = static_cast<float>(tunnel.distance(world_from_camera.translation(),
                                                  rotation * Eigen::Vector3d(r.x(), r.y(), 1.0)));
    }
  }
  return depth;
}

RoadwayFrame roadway_frame(const cloud::RayGrid& rays, double x_m) {
  RoadwayFrame f;
  f.world_from_camera = roadway_pose(x_m);
  f.depth_m = render_roadway_depth(ArchedTunnel{}, rays, f.world_from_camera);
  f.points_world = transformed(cloud::backproject(f.depth_m, rays), f.world_from_camera);
  return f;
}

octomap::Pointcloud to_octomap(const PointCloud& cloud) {
  octomap::Pointcloud out;
  out.reserve(cloud.size());
  for (const Eigen::Vector3f& p : cloud.points) out.push_back(p.x(), p.y(), p.z());
  return out;
}

octomap::point3d to_octomap(const Eigen::Vector3d& p) {
  return {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
}

Agreement classification_agreement(const OccupancyMap& ours, const octomap::OcTree& theirs) {
  constexpr int kOffset = 32768;  // OctoMap's key of the voxel at the origin
  std::size_t same = 0, total = 0;
  for (auto it = theirs.begin_leafs(), end = theirs.end_leafs(); it != end; ++it) {
    const octomap::OcTreeKey k = it.getIndexKey();
    const int edge = 1 << (theirs.getTreeDepth() - it.getDepth());
    const bool occupied = theirs.isNodeOccupied(*it);
    for (int i = 0; i < edge * edge * edge; ++i) {
      const VoxelState s =
          ours.state(VoxelKey{k[0] - kOffset + i % edge, k[1] - kOffset + (i / edge) % edge,
                              k[2] - kOffset + i / (edge * edge)});
      same += s != VoxelState::kUnknown && (s == VoxelState::kOccupied) == occupied;
      ++total;
    }
  }
  ours.for_each_known_voxel([&](const VoxelKey& k, float) {
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(k.x + kOffset),
                                 static_cast<octomap::key_type>(k.y + kOffset),
                                 static_cast<octomap::key_type>(k.z + kOffset));
    if (!theirs.search(key)) ++total;  // known to us only: a disagreement
  });
  return {total == 0 ? 1.0 : static_cast<double>(same) / static_cast<double>(total), total};
}

namespace {

using Clock = std::chrono::steady_clock;

// Median over repetitions of the time of run(state), where make() builds a fresh state
// outside the timing (an empty map) and destroys it outside the timing too.
template <class Make, class Run>
double median_seconds(int repetitions, Make&& make, Run&& run) {
  std::vector<double> times;
  for (int i = 0; i < std::max(1, repetitions); ++i) {
    auto state = make();
    const auto start = Clock::now();
    run(state);
    times.push_back(std::chrono::duration<double>(Clock::now() - start).count());
  }
  std::sort(times.begin(), times.end());
  return times[times.size() / 2];
}

void time_frame(const OctomapComparisonConfig& config, OctomapComparison& c) {
  const cloud::RayGrid rays(roadway_camera(config.width, config.height));
  const RoadwayFrame f = roadway_frame(rays, 10.0);
  const octomap::point3d origin = to_octomap(f.world_from_camera.translation());
  const octomap::Pointcloud points = to_octomap(f.points_world);
  const PointCloud down = cloud::voxel_downsample(f.points_world, config.map.resolution_m);
  const octomap::Pointcloud down_points = to_octomap(down);
  const double resolution = config.map.resolution_m, range = config.map.max_range_m;
  const int reps = config.repetitions;
  const auto ours = [&] { return OccupancyMap(config.map); };
  const auto theirs = [&] { return std::make_unique<octomap::OcTree>(resolution); };
  c.rays = f.points_world.size();
  c.downsampled_rays = down.size();
  c.threads = static_cast<int>(
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
  const auto depth = [&](OccupancyMap& m) {
    m.integrate_depth(f.depth_m, rays, f.world_from_camera);
  };
  c.ours_s = median_seconds(reps, ours, depth);
  {
    const tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    c.ours_single_thread_s = median_seconds(reps, ours, depth);
  }
  c.octomap_s =
      median_seconds(reps, theirs, [&](auto& t) { t->insertPointCloud(points, origin, range); });
  c.octomap_discretize_s = median_seconds(
      reps, theirs, [&](auto& t) { t->insertPointCloud(points, origin, range, false, true); });
  c.ours_downsampled_s = median_seconds(reps, ours, [&](OccupancyMap& m) {
    m.integrate_scan(down, f.world_from_camera.translation());
  });
  c.octomap_downsampled_s = median_seconds(
      reps, theirs, [&](auto& t) { t->insertPointCloud(down_points, origin, range); });
}

// Both maps after the frames every spacing_m over length_m; returns the frame count.
std::size_t insert_roadway(const OctomapComparisonConfig& config, double length_m,
                           OccupancyMap& ours, octomap::OcTree& theirs) {
  const cloud::RayGrid rays(roadway_camera(config.width, config.height));
  std::size_t frames = 0;
  for (double x = 0.0; x <= length_m + 1e-9; x += config.spacing_m, ++frames) {
    const RoadwayFrame f = roadway_frame(rays, x);
    ours.integrate_depth(f.depth_m, rays, f.world_from_camera);
    theirs.insertPointCloud(to_octomap(f.points_world),
                            to_octomap(f.world_from_camera.translation()), config.map.max_range_m);
  }
  return frames;
}

}  // namespace

MapSizes roadway_map_sizes(const OctomapComparisonConfig& config, double length_m) {
  OccupancyMap ours(config.map);
  octomap::OcTree theirs(config.map.resolution_m);
  MapSizes s;
  s.frames = insert_roadway(config, length_m, ours, theirs);
  s.ours_bytes = ours.memory_bytes();
  s.octomap_bytes = theirs.memoryUsage();
  s.ours_file_bytes = encode_map(ours).size();
  std::ostringstream ot, bt;
  theirs.write(ot);
  s.ot_file_bytes = ot.str().size();
  theirs.writeBinary(bt);
  s.bt_file_bytes = bt.str().size();
  ours.compress_max_likelihood();
  s.ours_ml_file_bytes = encode_map(ours).size();
  return s;
}

OctomapComparison compare_with_octomap(const OctomapComparisonConfig& config) {
  config.map.validate();
  OctomapComparison c;
  time_frame(config, c);
  {
    OccupancyMap ours(config.map);
    octomap::OcTree theirs(config.map.resolution_m);
    insert_roadway(config, config.agreement_length_m, ours, theirs);
    c.agreement = classification_agreement(ours, theirs);
  }
  c.sizes = roadway_map_sizes(config, config.memory_length_m);
  return c;
}

nlohmann::json to_json(const OctomapComparison& c) {
  const auto ms = [](double s) { return s * 1e3; };
  return {{"rays", c.rays},
          {"threads", c.threads},
          {"ours_ms", ms(c.ours_s)},
          {"ours_single_thread_ms", ms(c.ours_single_thread_s)},
          {"octomap_ms", ms(c.octomap_s)},
          {"speedup", c.octomap_s / c.ours_s},
          {"speedup_single_thread", c.octomap_s / c.ours_single_thread_s},
          {"discretize",
           {{"octomap_ms", ms(c.octomap_discretize_s)},
            {"speedup", c.octomap_discretize_s / c.ours_s}}},
          {"downsampled",
           {{"rays", c.downsampled_rays},
            {"ours_ms", ms(c.ours_downsampled_s)},
            {"octomap_ms", ms(c.octomap_downsampled_s)},
            {"speedup", c.octomap_downsampled_s / c.ours_downsampled_s}}},
          {"agreement", c.agreement.fraction},
          {"agreement_voxels", c.agreement.voxels},
          {"memory_frames", c.sizes.frames},
          {"ours_bytes", c.sizes.ours_bytes},
          {"octomap_bytes", c.sizes.octomap_bytes},
          {"ours_file_bytes", c.sizes.ours_file_bytes},
          {"ours_ml_file_bytes", c.sizes.ours_ml_file_bytes},
          {"ot_file_bytes", c.sizes.ot_file_bytes},
          {"bt_file_bytes", c.sizes.bt_file_bytes}};
}

}  // namespace minemap::occupancy
