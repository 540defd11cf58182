#pragma once
// Paths over the feasible set: a hybrid A* search whose states are continuous poses,
// merged by a key (cell of key_resolution_m, heading bin), expanded by arcs of the
// vehicle's turning radius forward and in reverse, every sample along each arc checked
// with the exact footprint test. The heuristic is the obstacle-aware 2-D distance to the
// goal over the cells where the vehicle's centre may stand.
//
// The same expansion flooded from a start without a goal gives the reachable region.

#include <optional>
#include <string>
#include <vector>

#include "minemap/feasible/footprint.hpp"

namespace minemap::feasible {

struct PlannerConfig {
  double key_resolution_m = 0.1;
  int heading_keys = 72;
  double min_step_m = 0.15;    // arc length of a primitive at least this ...
  double max_step_m = 1.0;     // ... and at most this (one heading key of turn in between)
  bool allow_reverse = true;   // mining machines shuttle: reversing is normal
  double reverse_cost = 1.5;   // cost per metre driven in reverse, relative to forward
  double switch_cost_m = 1.0;  // cost of changing direction
  double goal_tolerance_m = 0.2;
  double goal_heading_tolerance_deg = 10.0;
  std::size_t max_expansions = 3'000'000;
  // Throws InputError naming the value.
  void validate() const;
};

struct PathPose {
  double x = 0.0, y = 0.0, z = 0.0;  // z: the floor height under the centre
  double heading_rad = 0.0;
  double clearance_m = 0.0;  // FootprintChecker::clearance
  bool reverse = false;
};

enum class PlanStatus { kFound, kStartInfeasible, kGoalInfeasible, kNoPath };
[[nodiscard]] const char* to_string(PlanStatus status);

struct PlanResult {
  PlanStatus status = PlanStatus::kNoPath;
  std::string reason;          // why there is no path, naming the pose and the cell's state
  std::vector<PathPose> path;  // samples at most one cell apart, start to goal
  double length_m = 0.0;
  double min_clearance_m = 0.0;
  std::size_t expansions = 0;
  double seconds = 0.0;
};

[[nodiscard]] PlanResult plan_path(const FootprintChecker& checker, const Pose2& start,
                                   const Pose2& goal, PlannerConfig config = {});

// Floor cells the vehicle's centre reaches from the start by the planner's moves (any
// heading); empty when the start does not fit. 1 = reachable, per floor-grid cell.
struct ReachableRegion {
  std::vector<std::uint8_t> cells;
  std::size_t reachable_cells = 0;
  std::size_t expansions = 0;
};
[[nodiscard]] ReachableRegion reachable_region(const FootprintChecker& checker,
                                               const Pose2& start, PlannerConfig config = {});

// Why the vehicle does not fit at a pose, in words ("cell (x, y) m: step 0.25 m"), or "".
[[nodiscard]] std::string describe_misfit(const FootprintChecker& checker, const Pose2& pose);

}  // namespace minemap::feasible
