// `minemap feasible grid|check|plan|esdf`: where a vehicle of given size may go.

#include <spdlog/spdlog.h>

#include <chrono>
#include <memory>
#include <sstream>

#include "cli_support.hpp"
#include "commands.hpp"
#include "minemap/core/error.hpp"
#include "minemap/feasible/domain.hpp"
#include "minemap/feasible/esdf_file.hpp"
#include "minemap/feasible/top_view.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/image_io.hpp"
#include "minemap/occupancy/octomap_interop.hpp"
#include "minemap/pipeline/feasible_stage.hpp"
#include "minemap/sim/recording.hpp"
#include "minemap/sim/roadway.hpp"

namespace minemap::app {

namespace fs = std::filesystem;
using namespace minemap::feasible;

namespace {

struct DomainOptions {
  std::string map, vehicle;
  bool unknown_is_free = false;
  int headings = 16;
  bool json = false;
};

void add_domain_options(CLI::App* s, DomainOptions& o) {
  s->add_option("--map", o.map, "Occupancy map (.mmap, or OctoMap .bt / .ot)")->required();
  s->add_option("--vehicle", o.vehicle, "Vehicle file (YAML or JSON, docs/feasible.md)")
      ->required();
  s->add_flag("--unknown-is-free", o.unknown_is_free,
              "Count unknown space above the floor as free (unsafe; off by default)");
  s->add_option("--headings", o.headings, "Heading bins of the feasibility grid (1..32)")
      ->default_val(16);
  s->add_flag("--json", o.json, "Print the figures as JSON");
}

FeasibleDomain build_domain(const DomainOptions& o) {
  const io::VehicleConfig vehicle = io::read_vehicle_config(o.vehicle);
  const occupancy::OccupancyMap map = occupancy::read_map_file(o.map);
  DomainConfig config;
  config.floor.unknown_is_free = o.unknown_is_free;
  config.heading_bins = o.headings;
  if (o.unknown_is_free) spdlog::warn("--unknown-is-free: unobserved space counts as free");
  return FeasibleDomain(map, vehicle, config);
}

// "x,y,heading_deg" -> pose.
Pose2 parse_pose(const std::string& flag, const std::string& text) {
  std::istringstream in(text);
  double x = 0, y = 0, h = 0;
  char c1 = 0, c2 = 0;
  in >> x >> c1 >> y >> c2 >> h;
  if (!in || c1 != ',' || c2 != ',' || !(in >> std::ws).eof() || !std::isfinite(x) ||
      !std::isfinite(y) || !std::isfinite(h)) {
    throw InputError(flag + " '" + text + "': expected x,y,heading_deg (three finite numbers)");
  }
  return {x, y, h * M_PI / 180.0};
}

struct GridOptions {
  DomainOptions domain;
  std::string out, from, truth;
};

// The simulated world of a `minemap sim` recording (its metadata.json); InputError otherwise.
sim::World recorded_world(const std::string& recording) {
  const std::optional<sim::RoadwayConfig> config = sim::recorded_roadway_config(recording);
  if (!config) {
    throw InputError("--truth " + recording +
                     ": not a minemap sim recording (no roadway config in metadata.json)");
  }
  return sim::generate_roadway(*config).world;
}

void run_grid(const GridOptions& o) {
  const std::optional<sim::World> world =
      o.truth.empty() ? std::nullopt : std::optional(recorded_world(o.truth));
  const FeasibleDomain d = build_domain(o.domain);
  io::ensure_directory(o.out);
  const fs::path out(o.out);
  nlohmann::json summary = d.summary();
  if (world)
    summary.update(
        pipeline::score_against_world(d, *world, pipeline::FeasibleStageConfig{}.score_stride)
            .report);
  std::optional<ReachableRegion> reachable;
  TopViewLayers layers{&d.headings(), nullptr, nullptr, std::nullopt, std::nullopt};
  if (!o.from.empty()) {
    const Pose2 start = parse_pose("--from", o.from);
    reachable = reachable_region(d.checker(), start);
    layers.reachable = &reachable->cells;
    layers.start = start;
    summary["reachable_cells"] = reachable->reachable_cells;
    summary["reachable_area_m2"] =
        reachable->reachable_cells * d.floor().resolution_m * d.floor().resolution_m;
    if (reachable->reachable_cells == 0)
      summary["reachable_reason"] = describe_misfit(d.checker(), start);
  }
  io::write_image(out / "feasible.png",
                  render_top_view(d.floor(), layers, "feasible domain: " + d.vehicle().name));
  write_map_server(out / "feasible.pgm", out / "feasible.yaml", d.floor());
  io::write_text_atomically(out / "feasible.json", summary.dump(2) + "\n");
  if (o.domain.json) {
    print_json(summary);
  } else {
    spdlog::info(
        "feasible: {} of {} floor cells feasible, vehicle '{}' fits at {} cells ({:.1f} m2); "
        "floor {:.3f} s, {} headings {:.3f} s; wrote {}",
        summary["floor_cells"]["feasible"].get<std::size_t>(), d.floor().cells.size(),
        d.vehicle().name, d.headings().cells_with_any_heading(),
        summary["vehicle_feasible_area_m2"].get<double>(), d.floor_seconds(), d.headings().bins,
        d.headings_seconds(), out.string());
    if (world) {
      spdlog::info(
          "feasible: against the world of {}: false feasible {} of {} poses, recall "
          "{:.1f} %",
          o.truth, summary["false_feasible"].get<std::size_t>(),
          summary["map_feasible_poses"].get<std::size_t>(),
          100.0 * summary["feasible_recall"].get<double>());
    }
  }
}

struct CheckOptions {
  DomainOptions domain;
  std::string pose;
};

void run_check(const CheckOptions& o) {
  DomainOptions options = o.domain;
  options.headings = 1;  // the grid is not needed: only the one pose is checked
  const FeasibleDomain d = build_domain(options);
  const Pose2 pose = parse_pose("--pose", o.pose);
  const std::string why = describe_misfit(d.checker(), pose);
  const Eigen::Vector2i c = d.floor().cell_of({pose.x, pose.y});
  nlohmann::json j = {{"x", pose.x},
                      {"y", pose.y},
                      {"heading_deg", pose.heading_rad * 180.0 / M_PI},
                      {"feasible", why.empty()},
                      {"clearance_m", why.empty() ? d.checker().clearance(pose) : 0.0}};
  if (d.floor().contains(c.x(), c.y()) && d.floor().at(c.x(), c.y()).has_floor()) {
    j["floor_z"] = d.floor().at(c.x(), c.y()).floor_z;
  }
  if (!why.empty()) j["reason"] = why;
  if (o.domain.json) {
    print_json(j);
  } else if (why.empty()) {
    std::printf("feasible: the vehicle fits, clearance %.3f m\n", j["clearance_m"].get<double>());
  } else {
    std::printf("infeasible: %s\n", why.c_str());
  }
}

struct PlanOptions {
  DomainOptions domain;
  std::string from, to, out, png;
};

void run_plan(const PlanOptions& o) {
  DomainOptions options = o.domain;
  options.headings = o.png.empty() ? 1 : options.headings;
  const FeasibleDomain d = build_domain(options);
  const PlanResult plan =
      plan_path(d.checker(), parse_pose("--from", o.from), parse_pose("--to", o.to));
  const nlohmann::json j = to_json(plan);
  io::write_text_atomically(o.out, j.dump(2) + "\n");
  fs::path csv(o.out);
  csv.replace_extension(".csv");
  io::write_text_atomically(csv, to_csv(plan));
  if (!o.png.empty()) {
    const TopViewLayers layers{&d.headings(), nullptr, &plan.path, parse_pose("--from", o.from),
                               parse_pose("--to", o.to)};
    io::write_image(o.png, render_top_view(d.floor(), layers, "path: " + d.vehicle().name));
  }
  if (o.domain.json) {
    nlohmann::json brief = j;
    brief.erase("poses");
    print_json(brief);
  }
  if (plan.status != PlanStatus::kFound) throw InputError("no path: " + plan.reason);
  if (!o.domain.json) {
    spdlog::info(
        "path: {:.2f} m, minimum clearance {:.3f} m, {} poses, {} expansions, {:.3f} s; wrote {} "
        "and {}",
        plan.length_m, plan.min_clearance_m, plan.path.size(), plan.expansions, plan.seconds, o.out,
        csv.string());
  }
}

struct EsdfOptions {
  std::string map, out, png;
  double max_distance = 2.0;
  double slice_z = 1.0;
  bool unknown_is_free = false, json = false;
};

void run_esdf(const EsdfOptions& o) {
  const occupancy::OccupancyMap map = occupancy::read_map_file(o.map);
  const auto t0 = std::chrono::steady_clock::now();
  const DistanceField field(map, {o.max_distance, !o.unknown_is_free});
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  save_distance_field(o.out, field);
  if (!o.png.empty()) io::write_image(o.png, render_distance_slice(field, o.slice_z));
  const nlohmann::json j = {{"blocks", field.block_count()},
                            {"memory_bytes", field.memory_bytes()},
                            {"max_distance_m", o.max_distance},
                            {"unknown_is_obstacle", !o.unknown_is_free},
                            {"build_seconds", seconds}};
  if (o.json) {
    print_json(j);
  } else {
    spdlog::info("esdf: {} blocks, {:.1f} MB, built in {:.3f} s; wrote {}", field.block_count(),
                 field.memory_bytes() / 1e6, seconds, o.out);
  }
}

}  // namespace

void add_feasible_command(CLI::App& root, Action& action) {
  CLI::App* f = root.add_subcommand(
      "feasible", "Where a vehicle fits: floor grid, pose check, paths, distance field");
  f->require_subcommand(1);

  auto grid = std::make_shared<GridOptions>();
  CLI::App* g = f->add_subcommand("grid",
                                  "Floor grid, per-heading feasibility and reasons: "
                                  "DIR/feasible.png, .json, .pgm + .yaml (ROS map_server)");
  add_domain_options(g, grid->domain);
  g->add_option("--out", grid->out, "Output folder (only the four feasible.* files are written)")
      ->required();
  g->add_option("--from", grid->from, "Start pose x,y,heading_deg: also the reachable region");
  g->add_option("--truth", grid->truth,
                "A minemap sim recording whose world the map is of: score false feasible and "
                "recall against it (feasible.json)");
  g->callback([grid, &action] { action = [grid] { run_grid(*grid); }; });

  auto check = std::make_shared<CheckOptions>();
  CLI::App* c = f->add_subcommand("check", "Does the vehicle fit at a pose, and if not, why");
  add_domain_options(c, check->domain);
  c->add_option("--pose", check->pose, "x,y,heading_deg")->required();
  c->callback([check, &action] { action = [check] { run_check(*check); }; });

  auto plan = std::make_shared<PlanOptions>();
  CLI::App* p = f->add_subcommand(
      "plan",
      "A path from pose A to pose B over the feasible set (hybrid A*); exit 1 when there is none");
  add_domain_options(p, plan->domain);
  p->add_option("--from", plan->from, "Start x,y,heading_deg")->required();
  p->add_option("--to", plan->to, "Goal x,y,heading_deg")->required();
  p->add_option("--out", plan->out, "Path JSON (a CSV is written beside it)")->required();
  p->add_option("--png", plan->png, "Top view with the path");
  p->callback([plan, &action] { action = [plan] { run_plan(*plan); }; });

  auto esdf = std::make_shared<EsdfOptions>();
  CLI::App* e = f->add_subcommand("esdf", "Exact Euclidean distance field of the map's free space");
  e->add_option("--map", esdf->map, "Occupancy map (.mmap, .bt or .ot)")->required();
  e->add_option("--out", esdf->out, "Distance-field file")->required();
  e->add_option("--max-distance", esdf->max_distance, "Cap in metres")->default_val(2.0);
  e->add_flag("--unknown-is-free", esdf->unknown_is_free, "Unknown voxels are not obstacles");
  e->add_option("--slice", esdf->slice_z, "Height of the slice picture (m)")->default_val(1.0);
  e->add_option("--png", esdf->png, "Slice picture");
  e->add_flag("--json", esdf->json, "Print the figures as JSON");
  e->callback([esdf, &action] { action = [esdf] { run_esdf(*esdf); }; });
}

}  // namespace minemap::app
