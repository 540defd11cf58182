// The soak (issue 15): a long simulated roadway, rendered frame by frame in memory, through
// the SLAM system (default single-threaded mode) and the occupancy map integrated with the
// SLAM poses. Reports the process's memory every 100 m (MB per 100 m over the first and the
// second half), the per-frame time of SLAM + occupancy (the last tenth over the first tenth,
// from 50 m on, wall and process CPU time, as bench_occupancy's growth benchmark), the
// trajectory's APE, and the map's size. `make soak` links it with LeakSanitizer, which reports
// any leak when the process exits (and then exits non-zero).
//   soak_roadway [--length M] [--rate HZ] [--speed MPS] [--every N] [--seed S] [--json FILE]

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <string>
#include <vector>

#include "minemap/cloud/ray_grid.hpp"
#include "minemap/eval/trajectory_metrics.hpp"
#include "minemap/occupancy/occupancy_map.hpp"
#include "minemap/sim/render.hpp"
#include "minemap/sim/rig.hpp"
#include "minemap/sim/roadway.hpp"
#include "minemap/slam/system.hpp"

namespace {

using namespace minemap;
using Clock = std::chrono::steady_clock;

struct SoakConfig {
  double length_m = 2000.0;
  double rate_hz = 10.0;
  double speed_mps = 1.5;
  int occupancy_every = 3;
  std::uint64_t seed = 31;
  std::string json_path;
};

SoakConfig parse(int argc, char** argv) {
  SoakConfig c;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i], value = argv[i + 1];
    if (key == "--length")
      c.length_m = std::stod(value);
    else if (key == "--rate")
      c.rate_hz = std::stod(value);
    else if (key == "--speed")
      c.speed_mps = std::stod(value);
    else if (key == "--every")
      c.occupancy_every = std::stoi(value);
    else if (key == "--seed")
      c.seed = std::stoull(value);
    else if (key == "--json")
      c.json_path = value;
    else
      throw std::runtime_error("soak_roadway: unknown option " + key);
  }
  return c;
}

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Resident set size of this process [MB], from /proc/self/statm.
double resident_mb() {
  std::ifstream statm("/proc/self/statm");
  long pages = 0, resident = 0;
  statm >> pages >> resident;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / 1e6;
}

// Mean of the last tenth over the first tenth of the frames after `skip`.
double last_over_first_tenth(const std::vector<double>& t, std::size_t skip) {
  if (t.size() < skip + 20) return 0.0;
  const auto from = t.begin() + static_cast<std::ptrdiff_t>(skip);
  const auto window = (t.end() - from) / 10;
  const auto mean = [](auto a, auto b) {
    return std::accumulate(a, b, 0.0) / static_cast<double>(b - a);
  };
  return mean(t.end() - window, t.end()) / mean(from, from + window);
}

// Least-squares slope of y over x [y per unit x].
double slope(const std::vector<std::pair<double, double>>& xy) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& [x, y] : xy) sx += x, sy += y, sxx += x * x, sxy += x * y;
  const double n = static_cast<double>(xy.size());
  return (n * sxy - sx * sy) / std::max(1e-12, n * sxx - sx * sx);
}

struct Growth {
  std::vector<double> frame_s, frame_cpu_s, slam_ms, occupancy_ms;
  std::vector<std::pair<double, double>> rss_mb_at_m, map_mb_at_m;  // every 100 m
  std::vector<std::size_t> keyframes_at_100m;
  std::size_t tracked = 0, lost = 0;
  std::vector<std::size_t> lost_frames;  // the first 200
};

nlohmann::json summarize(const SoakConfig& c, const Growth& g, const Trajectory& truth,
                         const slam::SlamSystem& slam, const occupancy::OccupancyMap& map,
                         double wall_s) {
  const auto skip = static_cast<std::size_t>(50.0 / (c.speed_mps / c.rate_hz));
  std::vector<std::pair<double, double>> first, second;
  for (const auto& p : g.rss_mb_at_m) (p.first <= c.length_m / 2 ? first : second).push_back(p);
  nlohmann::json j;
  j["config"] = {{"length_m", c.length_m},
                 {"rate_hz", c.rate_hz},
                 {"speed_mps", c.speed_mps},
                 {"occupancy_every", c.occupancy_every},
                 {"seed", c.seed}};
  j["frames"] = g.frame_s.size();
  j["tracked"] = g.tracked;
  j["lost"] = g.lost;
  j["wall_s"] = wall_s;
  j["slam_total_s"] = std::accumulate(g.slam_ms.begin(), g.slam_ms.end(), 0.0) / 1e3;
  j["occupancy_total_s"] = std::accumulate(g.occupancy_ms.begin(), g.occupancy_ms.end(), 0.0) / 1e3;
  j["lost_frames"] = g.lost_frames;
  j["last_over_first_tenth_wall"] = last_over_first_tenth(g.frame_s, skip);
  j["last_over_first_tenth_cpu"] = last_over_first_tenth(g.frame_cpu_s, skip);
  j["slam_last_over_first_tenth_wall"] = last_over_first_tenth(g.slam_ms, skip);
  j["occupancy_last_over_first_tenth_wall"] = last_over_first_tenth(g.occupancy_ms, skip);
  j["rss_mb_per_100m"] = 100.0 * slope(g.rss_mb_at_m);
  j["rss_mb_per_100m_first_half"] = 100.0 * slope(first);
  j["rss_mb_per_100m_second_half"] = 100.0 * slope(second);
  j["occupancy_mb_per_100m"] = 100.0 * slope(g.map_mb_at_m);
  j["rss_mb_at_m"] = g.rss_mb_at_m;
  j["occupancy_mb_at_m"] = g.map_mb_at_m;
  j["keyframes_at_100m"] = g.keyframes_at_100m;
  j["keyframes"] = slam.map().keyframes().size();
  j["map_points"] = slam.map().points().size();
  j["occupancy_voxels_mb"] = static_cast<double>(map.memory_bytes()) / 1e6;
  const Trajectory estimate = slam.trajectory();
  if (estimate.size() >= 3) {
    eval::ApeConfig ape;
    ape.alignment = eval::Alignment::kSe3;
    j["ape_rmse_m"] = eval::compute_ape(truth, estimate, ape).statistics.rmse;
  }
  return j;
}

int run(const SoakConfig& c) {
  sim::RoadwayConfig roadway_config;
  roadway_config.seed = c.seed;
  roadway_config.length_m = c.length_m;
  const sim::Roadway roadway = sim::generate_roadway(roadway_config);
  sim::RigMotionConfig motion;
  motion.rate_hz = c.rate_hz;
  motion.speed_mps = c.speed_mps;
  motion.seed = c.seed;
  const Trajectory truth = sim::rig_trajectory(roadway.route_xy, roadway.closed_route, motion);
  const PinholeCamera camera = sim::oak_rgb_camera();
  const sim::Renderer renderer(camera, sim::RenderConfig{});
  const cloud::RayGrid rays(camera);
  slam::SlamSystem slam(camera);
  occupancy::OccupancyMap map;
  spdlog::info("soak: {:.0f} m, {} frames at {} Hz, {} m/s", c.length_m, truth.size(), c.rate_hz,
               c.speed_mps);

  Growth g;
  double travelled = 0.0, next_mark = 0.0;
  const auto start = Clock::now();
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const Rigid3d& pose = truth[i].world_from_camera;
    if (i > 0)
      travelled += (pose.translation() - truth[i - 1].world_from_camera.translation()).norm();
    const sim::RenderedFrame frame = renderer.render(roadway.world, pose, i);  // not timed
    const io::RgbdFrame input{truth[i].timestamp_s, truth[i].timestamp_s, frame.rgb, frame.depth_m};

    const auto t0 = Clock::now();
    const double cpu0 = process_cpu_seconds();
    const slam::FrameReport report = slam.process(input);
    const auto t1 = Clock::now();
    const bool has_pose = report.state == slam::TrackingState::kTracked ||
                          report.state == slam::TrackingState::kRelocalized;
    (has_pose ? g.tracked : g.lost) += 1;
    if (!has_pose && g.lost_frames.size() < 200) g.lost_frames.push_back(i);
    if (has_pose && i % static_cast<std::size_t>(c.occupancy_every) == 0) {
      const slam::SlamSystem::FrameAnchor& anchor = slam.anchors().back();
      if (const auto keyframe = slam.map().world_from_keyframe(anchor.reference)) {
        (void)map.integrate_depth(frame.depth_m, rays, *keyframe * anchor.keyframe_from_camera);
      }
    }
    const auto t2 = Clock::now();
    g.frame_s.push_back(std::chrono::duration<double>(t2 - t0).count());
    g.frame_cpu_s.push_back(process_cpu_seconds() - cpu0);
    g.slam_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    g.occupancy_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());

    if (travelled >= next_mark) {
      g.rss_mb_at_m.emplace_back(travelled, resident_mb());
      g.map_mb_at_m.emplace_back(travelled, static_cast<double>(map.memory_bytes()) / 1e6);
      g.keyframes_at_100m.push_back(slam.map().keyframes().size());
      spdlog::info(
          "soak: {:6.0f} m, frame {}, RSS {:.0f} MB, occupancy {:.1f} MB, {} keyframes, "
          "{} lost so far",
          travelled, i, g.rss_mb_at_m.back().second, g.map_mb_at_m.back().second,
          g.keyframes_at_100m.back(), g.lost);
      next_mark += 100.0;
    }
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  const nlohmann::json summary = summarize(c, g, truth, slam, map, wall_s);
  std::printf("%s\n", summary.dump(2).c_str());
  if (!c.json_path.empty()) std::ofstream(c.json_path) << summary.dump(2) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse(argc, argv));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "soak_roadway: %s\n", e.what());
    return 1;
  }
}
