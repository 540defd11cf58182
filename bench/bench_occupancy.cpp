// The occupancy map side by side with liboctomap, on identical input in one run:
// (1) one 640x480 roadway depth frame at 0.05 m and 5 m max range (307k rays),
// (2) OctoMap with discretize=true, and both with the scan voxel-downsampled,
// (3) memory and file sizes, (4) growth of a roadway from 50 m to 1 km,
// (5) the real Jinchuan mine scans with origins along the drift.
// `bench_occupancy --json` prints the summary (speedup, agreement, bytes) as one object.

#include <benchmark/benchmark.h>
#include <octomap/OcTree.h>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>
#include <string>

#include "minemap/cloud/voxel_filter.hpp"
#include "minemap/io/pcd.hpp"
#include "minemap/occupancy/map_file.hpp"
#include "minemap/occupancy/octomap_interop.hpp"
#include "roadway_scene.hpp"

namespace {

using minemap::PointCloud;
using minemap::Rigid3d;
using minemap::occupancy::OccupancyMap;
using Clock = std::chrono::steady_clock;

constexpr double kMaxRange = 5.0;

struct Frame {
  Rigid3d pose;
  cv::Mat depth;
  PointCloud points_world;
  octomap::Pointcloud octomap_points;
};

octomap::point3d to_octomap(const Eigen::Vector3d& p) {
  return {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
}

octomap::Pointcloud to_octomap(const PointCloud& cloud) {
  octomap::Pointcloud out;
  out.reserve(cloud.size());
  for (const Eigen::Vector3f& p : cloud.points) out.push_back(p.x(), p.y(), p.z());
  return out;
}

const minemap::cloud::RayGrid& roadway_rays() {
  static const minemap::cloud::RayGrid rays(minemap::bench::roadway_camera());
  return rays;
}

Frame make_frame(double x_m) {
  Frame f;
  f.pose = minemap::bench::roadway_pose(x_m);
  f.depth =
      minemap::bench::render_roadway_depth(minemap::bench::ArchedTunnel{}, roadway_rays(), f.pose);
  f.points_world =
      minemap::transformed(minemap::cloud::backproject(f.depth, roadway_rays()), f.pose);
  f.octomap_points = to_octomap(f.points_world);
  return f;
}

const Frame& frame() {
  static const Frame f = make_frame(10.0);
  return f;
}

std::unique_ptr<octomap::OcTree> octomap_tree() {
  auto tree = std::make_unique<octomap::OcTree>(0.05);
  return tree;  // liboctomap's defaults are the ones OccupancyConfig copies
}

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// --- (1) and (2): one frame into a fresh map ---------------------------------------------

void BM_OursDepthFrame(benchmark::State& state) {
  const Frame& f = frame();
  for (auto _ : state) {
    state.PauseTiming();
    OccupancyMap map;
    state.ResumeTiming();
    benchmark::DoNotOptimize(map.integrate_depth(f.depth, roadway_rays(), f.pose));
  }
  state.counters["rays"] = static_cast<double>(f.points_world.size());
}
BENCHMARK(BM_OursDepthFrame)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_OursScan(benchmark::State& state) {
  const Frame& f = frame();
  const tbb::global_control threads(tbb::global_control::max_allowed_parallelism,
                                    state.range(1) > 0 ? static_cast<std::size_t>(state.range(1))
                                                       : tbb::info::default_concurrency());
  const PointCloud cloud =
      state.range(0) ? minemap::cloud::voxel_downsample(f.points_world, 0.05) : f.points_world;
  for (auto _ : state) {
    state.PauseTiming();
    OccupancyMap map;
    state.ResumeTiming();
    benchmark::DoNotOptimize(map.integrate_scan(cloud, f.pose.translation()));
  }
  state.counters["rays"] = static_cast<double>(cloud.size());
}
// {downsampled, threads (0: all)}
BENCHMARK(BM_OursScan)
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0})
    ->ArgNames({"downsampled", "threads"})
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_OctomapInsertPointCloud(benchmark::State& state) {
  const Frame& f = frame();
  const bool downsampled = state.range(0) == 1, discretize = state.range(0) == 2;
  const octomap::Pointcloud cloud =
      downsampled ? to_octomap(minemap::cloud::voxel_downsample(f.points_world, 0.05))
                  : f.octomap_points;
  for (auto _ : state) {
    state.PauseTiming();
    auto tree = octomap_tree();
    state.ResumeTiming();
    tree->insertPointCloud(cloud, to_octomap(f.pose.translation()), kMaxRange, false, discretize);
  }
  state.counters["rays"] = static_cast<double>(cloud.size());
}
// 0: full scan, 1: voxel-downsampled scan, 2: full scan with discretize=true
BENCHMARK(BM_OctomapInsertPointCloud)
    ->MeasureProcessCPUTime()
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("variant")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// --- (3) memory and file sizes after a stretch of roadway ----------------------------------

struct Sizes {
  std::size_t ours_bytes = 0, octomap_bytes = 0, ours_file = 0, ours_ml_file = 0, bt_file = 0,
              ot_file = 0;
};

Sizes sizes_after(double length_m, double spacing_m) {
  OccupancyMap ours;
  auto theirs = octomap_tree();
  for (double x = 0.0; x <= length_m; x += spacing_m) {
    const Frame f = make_frame(x);
    ours.integrate_depth(f.depth, roadway_rays(), f.pose);
    theirs->insertPointCloud(f.octomap_points, to_octomap(f.pose.translation()), kMaxRange);
  }
  Sizes s;
  s.ours_bytes = ours.memory_bytes();
  s.octomap_bytes = theirs->memoryUsage();
  s.ours_file = minemap::occupancy::encode_map(ours).size();
  std::ostringstream ot;
  theirs->write(ot);
  s.ot_file = ot.str().size();
  std::ostringstream bt;
  theirs->writeBinary(bt);
  s.bt_file = bt.str().size();
  ours.compress_max_likelihood();
  s.ours_ml_file = minemap::occupancy::encode_map(ours).size();
  return s;
}

void BM_MemoryAndFiles(benchmark::State& state) {
  Sizes s;
  for (auto _ : state) s = sizes_after(static_cast<double>(state.range(0)), 0.5);
  state.counters["ours_bytes"] = static_cast<double>(s.ours_bytes);
  state.counters["octomap_bytes"] = static_cast<double>(s.octomap_bytes);
  state.counters["ours_file"] = static_cast<double>(s.ours_file);
  state.counters["ours_ml_file"] = static_cast<double>(s.ours_ml_file);
  state.counters["ot_file"] = static_cast<double>(s.ot_file);
  state.counters["bt_file"] = static_cast<double>(s.bt_file);
}
// 0 m: one frame; 20 m: 41 frames half a metre apart.
BENCHMARK(BM_MemoryAndFiles)
    ->Arg(0)
    ->Arg(20)
    ->ArgName("metres")
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

// --- (4) growth: 50 m to 1 km ---------------------------------------------------------------

struct Growth {
  std::vector<double> frame_s;
  std::map<int, double> memory_mb_at_m;  // every 50 m
  double first_to_last_ratio = 0.0, mb_per_100m = 0.0;
};

Growth grow_roadway(double length_m, double spacing_m) {
  Growth g;
  OccupancyMap map;
  int next_mark = 50;
  for (double x = 0.0; x <= length_m + 1e-9; x += spacing_m) {
    const Frame f = make_frame(x);  // rendering is not timed
    const auto start = Clock::now();
    map.integrate_depth(f.depth, roadway_rays(), f.pose);
    g.frame_s.push_back(seconds_since(start));
    if (x + 1e-9 >= next_mark) {
      g.memory_mb_at_m[next_mark] = map.memory_bytes() / 1e6;
      next_mark += 50;
    }
  }
  const auto mean = [](auto a, auto b) {
    return std::accumulate(a, b, 0.0) / static_cast<double>(b - a);
  };
  // From 50 m on, so that the first tenth is already a roadway and not an empty map.
  const auto from = g.frame_s.begin() + static_cast<std::ptrdiff_t>(50.0 / spacing_m);
  const std::size_t window =
      std::max<std::size_t>(1, static_cast<std::size_t>(g.frame_s.end() - from) / 10);
  g.first_to_last_ratio =
      mean(g.frame_s.end() - static_cast<std::ptrdiff_t>(window), g.frame_s.end()) /
      mean(from, from + static_cast<std::ptrdiff_t>(window));
  const auto& m = g.memory_mb_at_m;
  g.mb_per_100m =
      (m.rbegin()->second - m.begin()->second) / ((m.rbegin()->first - m.begin()->first) / 100.0);
  return g;
}

void BM_GrowthTo1km(benchmark::State& state) {
  Growth g;
  for (auto _ : state) g = grow_roadway(1000.0, 1.0);
  state.counters["frames"] = static_cast<double>(g.frame_s.size());
  state.counters["last_over_first_10pct"] = g.first_to_last_ratio;
  state.counters["MB_per_100m"] = g.mb_per_100m;
  state.counters["MB_at_50m"] = g.memory_mb_at_m.begin()->second;
  state.counters["MB_at_1km"] = g.memory_mb_at_m.rbegin()->second;
}
BENCHMARK(BM_GrowthTo1km)->Iterations(1)->Unit(benchmark::kSecond);

// --- (5) the real Jinchuan mine scans ----------------------------------------------------

// A raw scan cut into 10 m x 10 m cells, each seen from its points' centroid (the scans
// come without sensor poses; a cell's centroid lies inside its drift).
struct Scan {
  Eigen::Vector3d origin;
  PointCloud points;
};

std::vector<Scan> jinchuan_scans() {
  const std::filesystem::path file = std::filesystem::path(MINEMAP_SHARED_DATA_DIR) /
                                     "jinchuan_mine_lidar_pcd/dataset/2025-04-21-11-04-46.pcd";
  if (!std::filesystem::exists(file)) return {};
  const PointCloud cloud = minemap::io::read_pcd(file);
  std::map<std::pair<int, int>, Scan> cells;
  for (const Eigen::Vector3f& p : cloud.points) {
    cells[{static_cast<int>(std::floor(p.x() / 10.0f)),
           static_cast<int>(std::floor(p.y() / 10.0f))}]
        .points.points.push_back(p);
  }
  std::vector<Scan> scans;
  for (auto& [cell, scan] : cells) {
    if (scan.points.size() < 100) continue;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3f& p : scan.points.points) sum += p.cast<double>();
    scan.origin = sum / static_cast<double>(scan.points.size());
    scans.push_back(std::move(scan));
  }
  return scans;
}

double insert_jinchuan(const std::vector<Scan>& scans, OccupancyMap* ours,
                       octomap::OcTree* theirs) {
  const auto start = Clock::now();
  for (const Scan& s : scans) {
    if (ours) ours->integrate_scan(s.points, s.origin);
    if (theirs) theirs->insertPointCloud(to_octomap(s.points), to_octomap(s.origin), 15.0);
  }
  return seconds_since(start);
}

minemap::occupancy::OccupancyConfig jinchuan_config() {
  minemap::occupancy::OccupancyConfig c;
  c.max_range_m = 15.0;
  return c;
}

void BM_JinchuanOurs(benchmark::State& state) {
  const std::vector<Scan> scans = jinchuan_scans();
  if (scans.empty()) state.SkipWithError("../shared/data/jinchuan_mine_lidar_pcd not found");
  for (auto _ : state) {
    OccupancyMap map(jinchuan_config());
    insert_jinchuan(scans, &map, nullptr);
    state.counters["bytes"] = static_cast<double>(map.memory_bytes());
  }
}
BENCHMARK(BM_JinchuanOurs)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

void BM_JinchuanOctomap(benchmark::State& state) {
  const std::vector<Scan> scans = jinchuan_scans();
  if (scans.empty()) state.SkipWithError("../shared/data/jinchuan_mine_lidar_pcd not found");
  for (auto _ : state) {
    octomap::OcTree tree(0.05);
    insert_jinchuan(scans, nullptr, &tree);
    state.counters["bytes"] = static_cast<double>(tree.memoryUsage());
  }
}
BENCHMARK(BM_JinchuanOctomap)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// --- the --json summary -------------------------------------------------------------------

// Median wall time of reps runs of f.
template <class F>
double median_seconds(int reps, F&& f) {
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    const auto start = Clock::now();
    f();
    t.push_back(seconds_since(start));
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// Of the voxels either map knows, the fraction both classify alike (occupied / free).
double agreement(const OccupancyMap& ours, const octomap::OcTree& theirs) {
  std::size_t same = 0, total = 0;
  for (auto it = theirs.begin_leafs(), end = theirs.end_leafs(); it != end; ++it) {
    const octomap::OcTreeKey k = it.getIndexKey();
    const int edge = 1 << (theirs.getTreeDepth() - it.getDepth());
    const bool occupied = theirs.isNodeOccupied(*it);
    for (int i = 0; i < edge * edge * edge; ++i) {
      const minemap::occupancy::VoxelState s = ours.state(
          minemap::occupancy::VoxelKey{k[0] - 32768 + i % edge, k[1] - 32768 + (i / edge) % edge,
                                       k[2] - 32768 + i / (edge * edge)});
      same += s != minemap::occupancy::VoxelState::kUnknown &&
              (s == minemap::occupancy::VoxelState::kOccupied) == occupied;
      ++total;
    }
  }
  ours.for_each_known_voxel([&](const minemap::occupancy::VoxelKey& k, float) {
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(k.x + 32768),
                                 static_cast<octomap::key_type>(k.y + 32768),
                                 static_cast<octomap::key_type>(k.z + 32768));
    if (!theirs.search(key)) ++total;
  });
  return total == 0 ? 1.0 : static_cast<double>(same) / static_cast<double>(total);
}

nlohmann::json frame_summary() {
  const Frame& f = frame();
  const octomap::point3d origin = to_octomap(f.pose.translation());
  const PointCloud down = minemap::cloud::voxel_downsample(f.points_world, 0.05);
  const octomap::Pointcloud down_octomap = to_octomap(down);
  const int reps = 5;
  const double ours = median_seconds(
      reps, [&] { OccupancyMap().integrate_depth(f.depth, roadway_rays(), f.pose); });
  const double ours_down =
      median_seconds(reps, [&] { OccupancyMap().integrate_scan(down, f.pose.translation()); });
  const double octo = median_seconds(
      reps, [&] { octomap_tree()->insertPointCloud(f.octomap_points, origin, kMaxRange); });
  const double octo_disc = median_seconds(reps, [&] {
    octomap_tree()->insertPointCloud(f.octomap_points, origin, kMaxRange, false, true);
  });
  const double octo_down = median_seconds(
      reps, [&] { octomap_tree()->insertPointCloud(down_octomap, origin, kMaxRange); });
  return {{"rays", f.points_world.size()},
          {"downsampled_rays", down.size()},
          {"ours_s", ours},
          {"octomap_s", octo},
          {"speedup", octo / ours},
          {"octomap_discretize_s", octo_disc},
          {"speedup_vs_discretize", octo_disc / ours},
          {"ours_downsampled_s", ours_down},
          {"octomap_downsampled_s", octo_down},
          {"speedup_downsampled", octo_down / ours_down}};
}

nlohmann::json summary(bool with_growth) {
  nlohmann::json j = frame_summary();
  OccupancyMap ours;
  auto theirs = octomap_tree();
  for (double x = 0.0; x <= 10.0; x += 0.5) {
    const Frame f = make_frame(x);
    ours.integrate_scan(f.points_world, f.pose.translation());
    theirs->insertPointCloud(f.octomap_points, to_octomap(f.pose.translation()), kMaxRange);
  }
  j["agreement"] = agreement(ours, *theirs);
  const Sizes s = sizes_after(20.0, 0.5);
  j["ours_bytes"] = s.ours_bytes;
  j["octomap_bytes"] = s.octomap_bytes;
  j["ours_file_bytes"] = s.ours_file;
  j["ours_ml_file_bytes"] = s.ours_ml_file;
  j["ot_file_bytes"] = s.ot_file;
  j["bt_file_bytes"] = s.bt_file;
  const std::vector<Scan> scans = jinchuan_scans();
  if (!scans.empty()) {
    OccupancyMap mine(jinchuan_config());
    octomap::OcTree tree(0.05);
    j["jinchuan"] = {{"scans", scans.size()},
                     {"ours_s", insert_jinchuan(scans, &mine, nullptr)},
                     {"octomap_s", insert_jinchuan(scans, nullptr, &tree)},
                     {"ours_bytes", mine.memory_bytes()},
                     {"octomap_bytes", tree.memoryUsage()},
                     {"agreement", agreement(mine, tree)}};
  }
  if (with_growth) {
    const Growth g = grow_roadway(1000.0, 1.0);
    nlohmann::json memory;
    for (const auto& [m, mb] : g.memory_mb_at_m) memory[std::to_string(m)] = mb;
    j["growth"] = {{"frames", g.frame_s.size()},
                   {"last_over_first_10pct", g.first_to_last_ratio},
                   {"mb_per_100m", g.mb_per_100m},
                   {"memory_mb_at_m", memory}};
  }
  return j;
}

}  // namespace

// --json [--growth]: the summary as one JSON object; otherwise Google Benchmark.
int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (std::find(args.begin(), args.end(), "--json") != args.end()) {
    const bool growth = std::find(args.begin(), args.end(), "--growth") != args.end();
    std::cout << summary(growth).dump(2) << std::endl;
    return 0;
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
