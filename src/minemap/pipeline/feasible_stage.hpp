#pragma once
// The feasible-domain stage of a run on a simulated recording: the domain of the vehicle in
// the map, its files, a path along the recording's route, and every figure that scores
// them against the simulated world (false feasible, recall, planned poses in collision,
// the path against the same planner's on the true world).

#include <filesystem>
#include <nlohmann/json.hpp>

#include "minemap/feasible/truth.hpp"
#include "minemap/geometry/rigid3.hpp"
#include "minemap/sim/world.hpp"

namespace minemap::pipeline {

struct FeasibleStageConfig {
  io::VehicleConfig vehicle;
  feasible::DomainConfig domain;
  int score_stride = 2;  // score every n-th cell (all headings)
};

// The world as the truth functions see it.
[[nodiscard]] feasible::WorldProbe probe_of(const sim::World& world);

// The world's exact occupancy at the given resolution as a map (rock and surfaces occupied,
// open space free): the map a perfect sensor would build.
[[nodiscard]] occupancy::OccupancyMap truth_map(const sim::World& world, double resolution_m);

// The domain scored against the world (every stride-th cell, all headings): false_feasible,
// its rate, feasible_recall, the pose counts, the first false-feasible poses with the world's
// reason (false_feasible_examples: x, y, heading_deg, reason) and the time it took. The
// truth columns come back too, for scoring paths.
struct WorldScore {
  nlohmann::json report;
  feasible::TruthColumns truth;
};
[[nodiscard]] WorldScore score_against_world(const feasible::FeasibleDomain& domain,
                                             const sim::World& world, int stride);

struct FeasibleStageResult {
  nlohmann::json report;
  std::vector<feasible::PathPose> path;  // empty when none was found
};

// Writes feasible.{png,json,pgm,yaml}, path.{json,csv} and vehicle.yaml into out. The path
// goes from the first route pose where the vehicle fits to the last. With a world (a
// simulated recording), every answer is scored against it; without, it is not.
[[nodiscard]] FeasibleStageResult run_feasible_stage(const occupancy::OccupancyMap& map,
                                                     const sim::World* world,
                                                     const Trajectory& route,
                                                     const FeasibleStageConfig& config,
                                                     const std::filesystem::path& out);

}  // namespace minemap::pipeline
