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
#include <cmath>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>
#include <string>

#include "minemap/cloud/voxel_filter.hpp"
#include "minemap/io/pcd.hpp"
#include "minemap/occupancy/benchmark.hpp"
#include "minemap/occupancy/map_file.hpp"
#include "minemap/occupancy/octomap_interop.hpp"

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

using minemap::occupancy::to_octomap;

const minemap::cloud::RayGrid& roadway_rays() {
  static const minemap::cloud::RayGrid rays(minemap::occupancy::roadway_camera());
  return rays;
}

Frame make_frame(double x_m) {
  minemap::occupancy::RoadwayFrame r = minemap::occupancy::roadway_frame(roadway_rays(), x_m);
  Frame f;
  f.pose = r.world_from_camera;
  f.depth = r.depth_m;
  f.points_world = std::move(r.points_world);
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

void BM_MemoryAndFiles(benchmark::State& state) {
  minemap::occupancy::MapSizes s;
  for (auto _ : state) {
    s = minemap::occupancy::roadway_map_sizes({}, static_cast<double>(state.range(0)));
  }
  state.counters["ours_bytes"] = static_cast<double>(s.ours_bytes);
  state.counters["octomap_bytes"] = static_cast<double>(s.octomap_bytes);
  state.counters["ours_file"] = static_cast<double>(s.ours_file_bytes);
  state.counters["ours_ml_file"] = static_cast<double>(s.ours_ml_file_bytes);
  state.counters["ot_file"] = static_cast<double>(s.ot_file_bytes);
  state.counters["bt_file"] = static_cast<double>(s.bt_file_bytes);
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
  std::vector<double> frame_s, frame_cpu_s;  // wall, and the process's CPU time
  std::map<int, double> memory_mb_at_m;      // every 50 m
  double first_to_last_ratio = 0.0, first_to_last_cpu_ratio = 0.0, mb_per_100m = 0.0;
  // The last tenth's frames on the full map over the same frames, integrated alternately,
  // on a map started 50 m before them (as large as the first tenth's map): load swings
  // of minutes between the first and the last tenth do not enter this ratio.
  double same_frames_ratio = 0.0, same_frames_cpu_ratio = 0.0;
};

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Mean of the last tenth over the first tenth, from 50 m on (so that the first tenth is
// already a roadway and not an empty map).
double last_over_first_tenth(const std::vector<double>& t, double spacing_m) {
  const auto mean = [](auto a, auto b) {
    return std::accumulate(a, b, 0.0) / static_cast<double>(b - a);
  };
  const auto from = t.begin() + static_cast<std::ptrdiff_t>(50.0 / spacing_m);
  const auto window =
      static_cast<std::ptrdiff_t>(std::max<std::ptrdiff_t>(1, (t.end() - from) / 10));
  return mean(t.end() - window, t.end()) / mean(from, from + window);
}

Growth grow_roadway(double length_m, double spacing_m) {
  Growth g;
  OccupancyMap map, fresh;
  const auto frames = static_cast<std::ptrdiff_t>(std::llround(length_m / spacing_m)) + 1;
  const auto from = static_cast<std::ptrdiff_t>(50.0 / spacing_m);
  const std::ptrdiff_t last_window = frames - std::max<std::ptrdiff_t>(1, (frames - from) / 10);
  double big_s = 0.0, big_cpu_s = 0.0, fresh_s = 0.0, fresh_cpu_s = 0.0;
  int next_mark = 50;
  for (std::ptrdiff_t i = 0; i < frames; ++i) {
    const double x = static_cast<double>(i) * spacing_m;
    const Frame f = make_frame(x);  // rendering is not timed
    const auto integrate_fresh = [&] {
      if (i < last_window - from) return;
      const auto start = Clock::now();
      const double cpu_start = process_cpu_seconds();
      fresh.integrate_depth(f.depth, roadway_rays(), f.pose);
      if (i >= last_window) {
        fresh_cpu_s += process_cpu_seconds() - cpu_start;
        fresh_s += seconds_since(start);
      }
    };
    if (i % 2 == 1) integrate_fresh();  // alternate which map sees the frame first
    const auto start = Clock::now();
    const double cpu_start = process_cpu_seconds();
    map.integrate_depth(f.depth, roadway_rays(), f.pose);
    g.frame_cpu_s.push_back(process_cpu_seconds() - cpu_start);
    g.frame_s.push_back(seconds_since(start));
    if (i >= last_window) {
      big_cpu_s += g.frame_cpu_s.back();
      big_s += g.frame_s.back();
    }
    if (i % 2 == 0) integrate_fresh();
    if (x + 1e-9 >= next_mark) {
      g.memory_mb_at_m[next_mark] = map.memory_bytes() / 1e6;
      next_mark += 50;
    }
  }
  g.first_to_last_ratio = last_over_first_tenth(g.frame_s, spacing_m);
  g.first_to_last_cpu_ratio = last_over_first_tenth(g.frame_cpu_s, spacing_m);
  g.same_frames_ratio = big_s / fresh_s;
  g.same_frames_cpu_ratio = big_cpu_s / fresh_cpu_s;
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
  state.counters["last_over_first_10pct_cpu"] = g.first_to_last_cpu_ratio;
  state.counters["last_10pct_over_fresh_map"] = g.same_frames_ratio;
  state.counters["last_10pct_over_fresh_map_cpu"] = g.same_frames_cpu_ratio;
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

// Benchmarks 1-3 as `minemap bench occupancy --json`, then 5 and, with_growth, 4.
nlohmann::json summary(bool with_growth) {
  nlohmann::json j = minemap::occupancy::to_json(minemap::occupancy::compare_with_octomap({}));
  const std::vector<Scan> scans = jinchuan_scans();
  if (!scans.empty()) {
    OccupancyMap mine(jinchuan_config());
    octomap::OcTree tree(0.05);
    j["jinchuan"] = {
        {"scans", scans.size()},
        {"ours_s", insert_jinchuan(scans, &mine, nullptr)},
        {"octomap_s", insert_jinchuan(scans, nullptr, &tree)},
        {"ours_bytes", mine.memory_bytes()},
        {"octomap_bytes", tree.memoryUsage()},
        {"agreement", minemap::occupancy::classification_agreement(mine, tree).fraction}};
  }
  if (with_growth) {
    const Growth g = grow_roadway(1000.0, 1.0);
    nlohmann::json memory;
    for (const auto& [m, mb] : g.memory_mb_at_m) memory[std::to_string(m)] = mb;
    j["growth"] = {{"frames", g.frame_s.size()},
                   {"last_over_first_10pct", g.first_to_last_ratio},
                   {"last_over_first_10pct_cpu", g.first_to_last_cpu_ratio},
                   {"last_10pct_over_fresh_map", g.same_frames_ratio},
                   {"last_10pct_over_fresh_map_cpu", g.same_frames_cpu_ratio},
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
