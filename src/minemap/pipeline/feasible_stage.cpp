#include "minemap/pipeline/feasible_stage.hpp"

#include <spdlog/spdlog.h>

#include <chrono>

#include "minemap/feasible/top_view.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/image_io.hpp"
#include "minemap/sim/occupancy_grid.hpp"

namespace minemap::pipeline {

namespace fs = std::filesystem;
using namespace minemap::feasible;

feasible::WorldProbe probe_of(const sim::World& world) {
  return {
      [&world](const Eigen::Vector3d& p) { return world.distance(p); },
      [&world](const Eigen::Vector3d& o, const Eigen::Vector3d& d) { return world.cast(o, d).t; }};
}

occupancy::OccupancyMap truth_map(const sim::World& world, double resolution_m) {
  const sim::OccupancyGrid grid = sim::ground_truth_occupancy(world, resolution_m);
  occupancy::OccupancyMap map(occupancy::OccupancyConfig{.resolution_m = resolution_m});
  const float free = map.model().min, occupied = map.model().max;
  for (int z = 0; z < grid.size.z(); ++z) {
    for (int y = 0; y < grid.size.y(); ++y) {
      for (int x = 0; x < grid.size.x(); ++x) {
        const Eigen::Vector3d c = grid.center(x, y, z);
        const sim::VoxelState s = grid.states[grid.index(x, y, z)];
        map.set_log_odds(map.key(c), s == sim::VoxelState::kFree ? free : occupied);
      }
    }
  }
  return map;
}

namespace {

// The camera's position and the heading of its optical axis over the floor.
Pose2 route_pose(const StampedPose& p) {
  const Eigen::Vector3d t = p.world_from_camera.translation();
  const Eigen::Vector3d forward = p.world_from_camera.rotation() * Eigen::Vector3d::UnitZ();
  return {t.x(), t.y(), std::atan2(forward.y(), forward.x())};
}

// The first (or last) route pose where the vehicle fits.
std::optional<Pose2> first_fitting(const FootprintChecker& checker, const Trajectory& route,
                                   bool from_end) {
  for (std::size_t i = 0; i < route.size(); ++i) {
    const Pose2 p = route_pose(route[from_end ? route.size() - 1 - i : i]);
    if (checker.fits(p)) return p;
  }
  return std::nullopt;
}

}  // namespace

WorldScore score_against_world(const FeasibleDomain& domain, const sim::World& world, int stride) {
  const FloorGrid& grid = domain.floor();
  const Eigen::AlignedBox2d box(
      grid.center(0, 0) - Eigen::Vector2d::Constant(1.0),
      grid.center(grid.nx - 1, grid.ny - 1) + Eigen::Vector2d::Constant(1.0));
  const auto t0 = std::chrono::steady_clock::now();
  WorldScore out{{}, sample_truth_columns(probe_of(world), box, 0.7)};
  const FeasibleScore score = score_feasible(domain, out.truth, stride);
  nlohmann::json& r = out.report;
  r["false_feasible"] = score.false_feasible;
  r["false_feasible_rate"] = score.false_feasible_rate();
  r["feasible_recall"] = score.recall();
  r["scored_poses"] = score.poses;
  r["map_feasible_poses"] = score.map_feasible;
  r["truth_feasible_observed_poses"] = score.truth_feasible;
  r["false_feasible_examples"] = nlohmann::json::array();
  for (const FalseFeasiblePose& e : score.false_feasible_examples) {
    r["false_feasible_examples"].push_back({{"x", e.pose.x},
                                            {"y", e.pose.y},
                                            {"heading_deg", e.pose.heading_rad * 180.0 / M_PI},
                                            {"reason", e.reason}});
  }
  r["score_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

FeasibleStageResult run_feasible_stage(const occupancy::OccupancyMap& map, const sim::World* world,
                                       const Trajectory& route, const FeasibleStageConfig& config,
                                       const fs::path& out) {
  io::ensure_directory(out);
  io::write_vehicle_config(out / "vehicle.yaml", config.vehicle);
  const FeasibleDomain domain(map, config.vehicle, config.domain);
  nlohmann::json report = domain.summary();

  std::optional<TruthColumns> truth;
  if (world) {
    WorldScore score = score_against_world(domain, *world, config.score_stride);
    report.update(score.report);
    truth = std::move(score.truth);
  }

  const std::optional<Pose2> start = first_fitting(domain.checker(), route, false);
  const std::optional<Pose2> goal = first_fitting(domain.checker(), route, true);
  PlanResult plan;
  if (start && goal) {
    plan = plan_path(domain.checker(), *start, *goal);
    report["path"] = to_json(plan);
    report["path"].erase("poses");
    report["path"]["from"] = {start->x, start->y, start->heading_rad * 180.0 / M_PI};
    report["path"]["to"] = {goal->x, goal->y, goal->heading_rad * 180.0 / M_PI};
    io::write_text_atomically(out / "path.json", to_json(plan).dump(2) + "\n");
    io::write_text_atomically(out / "path.csv", to_csv(plan));
    if (world) {
      report["path"]["poses_in_collision"] = poses_in_collision(*truth, config.vehicle, plan.path);
      // The same planner over the world's exact occupancy.
      const occupancy::OccupancyMap exact = truth_map(*world, map.resolution());
      const FeasibleDomain ideal(exact, config.vehicle, {config.domain.floor, 1});
      const PlanResult best = plan_path(ideal.checker(), *start, *goal);
      report["path"]["truth_map_status"] = to_string(best.status);
      if (best.status == PlanStatus::kFound && plan.status == PlanStatus::kFound) {
        report["path"]["truth_map_length_m"] = best.length_m;
        report["path"]["length_ratio"] = plan.length_m / best.length_m;
      }
    }
  } else {
    report["path"] = {{"status", "no route pose where the vehicle fits"}};
  }
  const FloorGrid& grid = domain.floor();
  const TopViewLayers layers{&domain.headings(), nullptr, plan.path.empty() ? nullptr : &plan.path,
                             start, goal};
  io::write_image(out / "feasible.png",
                  render_top_view(grid, layers, "feasible domain: " + config.vehicle.name));
  write_map_server(out / "feasible.pgm", out / "feasible.yaml", grid);
  io::write_text_atomically(out / "feasible.json", report.dump(2) + "\n");
  spdlog::info(
      "feasible: '{}' fits at {} cells ({:.1f} m2){}; path {}", config.vehicle.name,
      domain.headings().cells_with_any_heading(), report["vehicle_feasible_area_m2"].get<double>(),
      world ? fmt::format("; false feasible {} of {} poses, recall {:.1f} %",
                          report["false_feasible"].get<std::uint64_t>(),
                          report["map_feasible_poses"].get<std::uint64_t>(),
                          100.0 * report["feasible_recall"].get<double>())
            : std::string(),
      plan.status == PlanStatus::kFound
          ? fmt::format("{:.2f} m, min clearance {:.2f} m", plan.length_m, plan.min_clearance_m)
          : plan.reason);
  return {report, plan.status == PlanStatus::kFound ? plan.path : std::vector<PathPose>{}};
}

}  // namespace minemap::pipeline
