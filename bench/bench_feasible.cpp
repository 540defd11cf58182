// The feasible domain's speed on a simulated 100 m roadway mapped from rendered depth:
// the distance field against dynamicEDT3D (OctoMap's own distance map) on the same map in
// the same process, full build and per-frame update; the 16-heading feasibility grid;
// planning along the roadway.

#include <benchmark/benchmark.h>
#include <dynamicEDT3D/dynamicEDTOctomap.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "minemap/cloud/ray_grid.hpp"
#include "minemap/feasible/distance_field.hpp"
#include "minemap/feasible/domain.hpp"
#include "minemap/occupancy/octomap_interop.hpp"
#include "minemap/pipeline/feasible_stage.hpp"
#include "minemap/pipeline/sim_mapping.hpp"
#include "minemap/sim/rig.hpp"
#include "minemap/sim/roadway.hpp"

namespace {

using namespace minemap;
using occupancy::OccupancyMap;

constexpr std::size_t kEvery = 4;          // frames integrated: every 4th of 30 Hz
constexpr std::size_t kUpdateFrames = 24;  // the last ones, frame by frame

struct Scene {
  sim::Roadway roadway;
  Trajectory poses;
  OccupancyMap before;  // all integrated frames but the last kUpdateFrames
  OccupancyMap full;
  std::vector<cv::Mat> last_depth;
  std::vector<Rigid3d> last_pose;
};

const Scene& scene() {
  static const Scene s = [] {
    sim::RoadwayConfig config;  // the clear 100 m roadway, seed 7
    Scene out{sim::generate_roadway(config), {}, OccupancyMap(), OccupancyMap(), {}, {}};
    out.poses = sim::rig_trajectory(out.roadway.route_xy, false, {});
    const std::size_t integrated = (out.poses.size() + kEvery - 1) / kEvery;
    const std::size_t split = (integrated - kUpdateFrames) * kEvery;
    const Trajectory head(out.poses.begin(),
                          out.poses.begin() + static_cast<std::ptrdiff_t>(split));
    pipeline::SimMappingConfig mapping;
    mapping.every = kEvery;
    mapping.occupancy.track_changes = true;  // the update benchmark takes the changes
    out.before = pipeline::map_simulated_route(out.roadway.world, head, mapping);
    out.full = out.before;
    const sim::Renderer renderer(sim::oak_rgb_camera(), {});
    const cloud::RayGrid rays(renderer.camera());
    for (std::size_t i = split; i < out.poses.size(); i += kEvery) {
      out.last_depth.push_back(
          renderer.render(out.roadway.world, out.poses[i].world_from_camera, i).depth_m);
      out.last_pose.push_back(out.poses[i].world_from_camera);
      out.full.integrate_depth(out.last_depth.back(), rays, out.last_pose.back());
    }
    return out;
  }();
  return s;
}

// The map's bounding box of known voxels, as OctoMap points.
std::pair<octomap::point3d, octomap::point3d> bounds(const OccupancyMap& map) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (std::size_t b = 0; b < map.block_count(); ++b) {
    const occupancy::VoxelKey k = map.block(b).block;
    const Eigen::Vector3d p(k.x * 8 * map.resolution(), k.y * 8 * map.resolution(),
                            k.z * 8 * map.resolution());
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p + Eigen::Vector3d::Constant(8 * map.resolution()));
  }
  return {octomap::point3d(lo.x(), lo.y(), lo.z()), octomap::point3d(hi.x(), hi.y(), hi.z())};
}

void BM_EsdfFullOurs(benchmark::State& state) {
  const OccupancyMap& map = scene().full;
  std::size_t blocks = 0, bytes = 0;
  for (auto _ : state) {
    const feasible::DistanceField field(map);
    blocks = field.block_count();
    bytes = field.memory_bytes();
  }
  state.counters["blocks"] = static_cast<double>(blocks);
  state.counters["memory_mb"] = static_cast<double>(bytes) / 1e6;
  state.counters["map_blocks"] = static_cast<double>(map.block_count());
}
BENCHMARK(BM_EsdfFullOurs)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

void BM_EsdfFullDynamicEDT3D(benchmark::State& state) {
  const OccupancyMap& map = scene().full;
  auto tree = occupancy::to_octree(map);
  const auto [lo, hi] = bounds(map);
  double max_diff = 0.0;
  std::size_t compared = 0;
  for (auto _ : state) {
    DynamicEDTOctomap edt(2.0f, tree.get(), lo, hi, true);
    edt.update();
    state.PauseTiming();
    const feasible::DistanceField ours(map);
    map.for_each_known_voxel([&](const occupancy::VoxelKey& k, float v) {
      if (map.model().classify(v) != occupancy::VoxelState::kFree) return;
      const Eigen::Vector3d c = occupancy::center_of(k, map.resolution());
      const float theirs = edt.getDistance(octomap::point3d(c.x(), c.y(), c.z()));
      if (theirs < 0.0f) return;  // outside their box
      max_diff = std::max(
          max_diff, std::abs(std::min(2.0, static_cast<double>(theirs)) - *ours.voxel_distance(k)));
      ++compared;
    });
    state.ResumeTiming();
  }
  state.counters["max_abs_diff_m"] = max_diff;
  state.counters["compared_voxels"] = static_cast<double>(compared);
}
BENCHMARK(BM_EsdfFullDynamicEDT3D)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// Milliseconds since t0.
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void report_frame_times(benchmark::State& state, const std::vector<double>& ms) {
  state.counters["median_ms_per_frame"] = median_of(ms);
  state.counters["max_ms_per_frame"] = *std::max_element(ms.begin(), ms.end());
}

// Times update(target, map, changes) once for each of the scene's last frames, the frame
// integrated into a copy of the map first (untimed); make(map) builds the target, record(result)
// keeps the update's figures (untimed). Returns the milliseconds per frame.
template <class Make, class Update, class Record>
std::vector<double> time_frame_updates(benchmark::State& state, Make make, Update update,
                                       Record record) {
  const Scene& s = scene();
  const cloud::RayGrid rays(sim::oak_rgb_camera());
  std::vector<double> ms;
  for (auto _ : state) {
    state.PauseTiming();
    OccupancyMap map = s.before;
    auto target = make(map);
    (void)map.take_changes();
    for (std::size_t i = 0; i < s.last_depth.size(); ++i) {
      map.integrate_depth(s.last_depth[i], rays, s.last_pose[i]);
      const std::vector<occupancy::VoxelKey> changed = map.take_changes();
      const auto t0 = std::chrono::steady_clock::now();
      state.ResumeTiming();
      const auto result = update(target, map, changed);
      state.PauseTiming();
      ms.push_back(ms_since(t0));
      record(result);
    }
    state.ResumeTiming();
  }
  return ms;
}

// Per-frame incremental updates over the last frames of the run.
void BM_EsdfUpdateOurs(benchmark::State& state) {
  double changed_voxels = 0, moved = 0, window = 0, pass_changes[3] = {0, 0, 0};
  const std::vector<double> ms = time_frame_updates(
      state, [](const OccupancyMap& map) { return feasible::DistanceField(map); },
      [](feasible::DistanceField& field, const OccupancyMap& map,
         const std::vector<occupancy::VoxelKey>& changed) { return field.update(map, changed); },
      [&](const feasible::DistanceFieldUpdate& u) {
        changed_voxels += static_cast<double>(u.changed_voxels);
        moved += static_cast<double>(u.moved_voxels);
        window += static_cast<double>(u.window_voxels);
        for (int a = 0; a < 3; ++a) pass_changes[a] += static_cast<double>(u.pass_changes[a]);
      });
  report_frame_times(state, ms);
  const auto frames = static_cast<double>(ms.size());
  state.counters["changed_per_frame"] = changed_voxels / frames;
  state.counters["moved_per_frame"] = moved / frames;
  state.counters["window_voxels_per_frame"] = window / frames;
  state.counters["x_pass_changes_per_frame"] = pass_changes[0] / frames;
  state.counters["xy_pass_changes_per_frame"] = pass_changes[1] / frames;
  state.counters["distance_changes_per_frame"] = pass_changes[2] / frames;
}
BENCHMARK(BM_EsdfUpdateOurs)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

void BM_EsdfUpdateDynamicEDT3D(benchmark::State& state) {
  const Scene& s = scene();
  const cloud::RayGrid rays(sim::oak_rgb_camera());
  std::vector<double> ms;
  for (auto _ : state) {
    state.PauseTiming();
    auto tree = occupancy::to_octree(s.before);
    const auto [lo, hi] = bounds(s.full);
    DynamicEDTOctomap edt(2.0f, tree.get(), lo, hi, true);
    edt.update();
    tree->enableChangeDetection(true);
    tree->resetChangeDetection();
    for (std::size_t i = 0; i < s.last_depth.size(); ++i) {
      octomap::Pointcloud cloud;
      const PointCloud points = cloud::backproject(s.last_depth[i], rays, {0.1f, 100.0f, 1});
      for (const Eigen::Vector3f& p : points.points) {
        const Eigen::Vector3d w = s.last_pose[i] * p.cast<double>();
        cloud.push_back(static_cast<float>(w.x()), static_cast<float>(w.y()),
                        static_cast<float>(w.z()));
      }
      const Eigen::Vector3d o = s.last_pose[i].translation();
      tree->insertPointCloud(cloud, octomap::point3d(o.x(), o.y(), o.z()), 5.0, false, true);
      const auto t0 = std::chrono::steady_clock::now();
      state.ResumeTiming();
      edt.update();
      state.PauseTiming();
      ms.push_back(ms_since(t0));
    }
    state.ResumeTiming();
  }
  report_frame_times(state, ms);
}
BENCHMARK(BM_EsdfUpdateDynamicEDT3D)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

io::VehicleConfig shuttle_car() {
  return io::read_vehicle_config(MINEMAP_SOURCE_DIR "/config/vehicles/shuttle-car.yaml");
}
io::VehicleConfig inspection_robot() {
  return io::read_vehicle_config(MINEMAP_SOURCE_DIR "/config/vehicles/inspection-robot.yaml");
}

void BM_FeasibilityGrid16Headings(benchmark::State& state) {
  const io::VehicleConfig v = state.range(0) == 0 ? inspection_robot() : shuttle_car();
  std::size_t cells = 0;
  for (auto _ : state) {
    const feasible::FeasibleDomain d(scene().full, v);
    cells = d.headings().cells_with_any_heading();
    state.counters["floor_s"] = d.floor_seconds();
    state.counters["headings_s"] = d.headings_seconds();
  }
  state.counters["vehicle_cells"] = static_cast<double>(cells);
  state.SetLabel(v.name);
}
BENCHMARK(BM_FeasibilityGrid16Headings)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);

// The feasible domain (floor grid, footprint distances, 16 headings) updated from each of the
// last frames' changed voxels, against the full build on the same maps
// (BM_FeasibilityGrid16Headings).
void BM_FeasibilityGridUpdate(benchmark::State& state) {
  const io::VehicleConfig v = state.range(0) == 0 ? inspection_robot() : shuttle_car();
  double tiles = 0, status = 0, masks = 0, grew = 0;
  std::vector<double> floor_ms, checker_ms, headings_ms;
  const std::vector<double> ms = time_frame_updates(
      state, [&](const OccupancyMap& map) { return feasible::FeasibleDomain(map, v); },
      [](feasible::FeasibleDomain& domain, const OccupancyMap& map,
         const std::vector<occupancy::VoxelKey>& changed) { return domain.update(map, changed); },
      [&](const feasible::FeasibleDomain::Update& u) {
        tiles += static_cast<double>(u.tiles_classified);
        status += static_cast<double>(u.status_changes);
        masks += static_cast<double>(u.masks_recomputed);
        grew += u.grew ? 1.0 : 0.0;
        floor_ms.push_back(1e3 * u.floor_s);
        checker_ms.push_back(1e3 * u.checker_s);
        headings_ms.push_back(1e3 * u.headings_s);
      });
  state.counters["floor_median_ms"] = median_of(floor_ms);
  state.counters["checker_median_ms"] = median_of(checker_ms);
  state.counters["headings_median_ms"] = median_of(headings_ms);
  report_frame_times(state, ms);
  const auto frames = static_cast<double>(ms.size());
  state.counters["tiles_classified_per_frame"] = tiles / frames;
  state.counters["status_changes_per_frame"] = status / frames;
  state.counters["masks_per_frame"] = masks / frames;
  state.counters["grew_frames"] = grew;
  state.SetLabel(v.name);
}
BENCHMARK(BM_FeasibilityGridUpdate)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

// From the first to the last route pose where the robot fits, across the roadway.
void BM_PlanAlongTheRoadway(benchmark::State& state) {
  const feasible::FeasibleDomain d(scene().full, inspection_robot());
  std::optional<feasible::Pose2> start, goal;
  const auto pose = [](const StampedPose& p) {
    const Eigen::Vector3d t = p.world_from_camera.translation();
    const Eigen::Vector3d f = p.world_from_camera.rotation() * Eigen::Vector3d::UnitZ();
    return feasible::Pose2{t.x(), t.y(), std::atan2(f.y(), f.x())};
  };
  for (const StampedPose& p : scene().poses) {
    if (d.checker().fits(pose(p))) {
      if (!start) start = pose(p);
      goal = pose(p);
    }
  }
  feasible::PlanResult plan;
  for (auto _ : state) plan = feasible::plan_path(d.checker(), *start, *goal);
  state.counters["found"] = plan.status == feasible::PlanStatus::kFound;
  state.counters["length_m"] = plan.length_m;
  state.counters["straight_m"] = std::hypot(goal->x - start->x, goal->y - start->y);
  state.counters["expansions"] = static_cast<double>(plan.expansions);
}
BENCHMARK(BM_PlanAlongTheRoadway)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

// The same planner from the first to the last route pose where the robot fits on the world's
// exact occupancy (pipeline::truth_map): the whole 100 m roadway, through its junctions.
void BM_PlanAcrossTheRoadwayOnTheTrueWorld(benchmark::State& state) {
  const sim::Roadway roadway = sim::generate_roadway({});  // the clear 100 m roadway, seed 7
  const Trajectory poses = sim::rig_trajectory(roadway.route_xy, false, {});
  const occupancy::OccupancyMap exact = pipeline::truth_map(roadway.world, 0.05);
  const feasible::FeasibleDomain d(exact, inspection_robot(), {{}, 1});
  std::optional<feasible::Pose2> start, goal;
  double route_m = 0.0, start_s = -1.0, goal_s = 0.0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector3d t = poses[i].world_from_camera.translation();
    if (i > 0) route_m += (t - poses[i - 1].world_from_camera.translation()).head<2>().norm();
    const Eigen::Vector3d f = poses[i].world_from_camera.rotation() * Eigen::Vector3d::UnitZ();
    const feasible::Pose2 p{t.x(), t.y(), std::atan2(f.y(), f.x())};
    if (d.checker().fits(p)) {
      if (!start) {
        start = p;
        start_s = route_m;
      }
      goal = p;
      goal_s = route_m;
    }
  }
  feasible::PlanResult plan;
  for (auto _ : state) plan = feasible::plan_path(d.checker(), *start, *goal);
  state.counters["found"] = plan.status == feasible::PlanStatus::kFound;
  state.counters["length_m"] = plan.length_m;
  state.counters["route_between_m"] = goal_s - start_s;
  state.counters["expansions"] = static_cast<double>(plan.expansions);
  state.counters["junctions"] = roadway.summary.t_junctions + roadway.summary.cross_junctions;
}
BENCHMARK(BM_PlanAcrossTheRoadwayOnTheTrueWorld)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
