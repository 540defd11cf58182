#include "minemap/feasible/planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <queue>
#include <unordered_map>

#include "minemap/core/error.hpp"

namespace minemap::feasible {

namespace {

struct Node {
  Pose2 pose;
  double g = 0.0;
  std::int32_t parent = -1;
  double curvature = 0.0;  // of the arc from the parent
  double step = 0.0;       // signed arc length from the parent (negative: reverse)
};

double wrap(double angle) { return std::remainder(angle, 2.0 * M_PI); }

Pose2 advance(const Pose2& p, double curvature, double s) {
  if (std::abs(curvature) < 1e-12) {
    return {p.x + s * std::cos(p.heading_rad), p.y + s * std::sin(p.heading_rad), p.heading_rad};
  }
  const double h = p.heading_rad + curvature * s;
  return {p.x + (std::sin(h) - std::sin(p.heading_rad)) / curvature,
          p.y - (std::cos(h) - std::cos(p.heading_rad)) / curvature, wrap(h)};
}

// Obstacle-aware distance to the goal over key cells holding a feasible floor cell
// (8-connected Dijkstra); infinity where the goal cannot be reached on the floor.
class Heuristic {
 public:
  Heuristic(const FloorGrid& grid, const Pose2& goal, double key_res)
      : grid_(grid),
        scale_(std::max(1, static_cast<int>(std::lround(key_res / grid.resolution_m)))) {
    nx_ = (grid.nx + scale_ - 1) / scale_;
    ny_ = (grid.ny + scale_ - 1) / scale_;
    std::vector<std::uint8_t> open(static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_),
                                   0);
    for (int iy = 0; iy < grid.ny; ++iy) {
      for (int ix = 0; ix < grid.nx; ++ix) {
        if (grid.at(ix, iy).status == CellStatus::kFeasible)
          open[index(ix / scale_, iy / scale_)] = 1;
      }
    }
    cost_.assign(open.size(), std::numeric_limits<float>::infinity());
    const Eigen::Vector2i g = grid.cell_of({goal.x, goal.y});
    if (!grid.contains(g.x(), g.y())) return;
    using Item = std::pair<float, std::size_t>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
    const std::size_t start = index(g.x() / scale_, g.y() / scale_);
    cost_[start] = 0.0f;
    queue.push({0.0f, start});
    const double step = scale_ * grid.resolution_m;
    while (!queue.empty()) {
      const auto [c, i] = queue.top();
      queue.pop();
      if (c > cost_[i]) continue;
      const int x = static_cast<int>(i % static_cast<std::size_t>(nx_));
      const int y = static_cast<int>(i / static_cast<std::size_t>(nx_));
      for (int d = 0; d < 9; ++d) {
        const int dx = d % 3 - 1, dy = d / 3 - 1;
        if ((dx == 0 && dy == 0) || x + dx < 0 || y + dy < 0 || x + dx >= nx_ || y + dy >= ny_)
          continue;
        const std::size_t j = index(x + dx, y + dy);
        if (!open[j]) continue;
        const auto next = static_cast<float>(c + step * (dx != 0 && dy != 0 ? M_SQRT2 : 1.0));
        if (next < cost_[j]) {
          cost_[j] = next;
          queue.push({next, j});
        }
      }
    }
  }
  [[nodiscard]] double at(const Pose2& p) const {
    const Eigen::Vector2i c = grid_.cell_of({p.x, p.y});
    if (!grid_.contains(c.x(), c.y())) return std::numeric_limits<double>::infinity();
    // One key cell of slack keeps it a lower bound within the cell.
    return std::max(
        0.0, cost_[index(c.x() / scale_, c.y() / scale_)] - scale_ * grid_.resolution_m * M_SQRT2);
  }

 private:
  [[nodiscard]] std::size_t index(int x, int y) const {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(nx_) +
           static_cast<std::size_t>(x);
  }
  const FloorGrid& grid_;
  int scale_ = 1, nx_ = 0, ny_ = 0;
  std::vector<float> cost_;
};

// The search's moves: arcs of the turning radius (and straight), forward and reverse,
// each sampled at the grid's resolution for the footprint test.
struct Motion {
  double curvature = 0.0, step = 0.0;
};

std::vector<Motion> make_motions(const io::VehicleConfig& vehicle, const PlannerConfig& config) {
  const double radius = vehicle.min_turning_radius_m > 0.0 ? vehicle.min_turning_radius_m
                                                           : std::max(0.5, 0.5 * vehicle.width_m);
  const double bin = 2.0 * M_PI / config.heading_keys;
  const double step = std::clamp(radius * bin * 1.01, config.min_step_m, config.max_step_m);
  std::vector<Motion> out;
  for (const double direction : {1.0, -1.0}) {
    if (direction < 0.0 && !config.allow_reverse) continue;
    for (const double k : {-1.0 / radius, 0.0, 1.0 / radius}) out.push_back({k, direction * step});
  }
  return out;
}

class Search {
 public:
  Search(const FootprintChecker& checker, const PlannerConfig& config)
      : checker_(checker), config_(config), motions_(make_motions(checker.vehicle(), config)) {}

  // Whether every sample of the arc from p fits (the end included).
  [[nodiscard]] bool arc_fits(const Pose2& p, const Motion& m) const {
    const double res = checker_.grid().resolution_m;
    const int samples = std::max(1, static_cast<int>(std::ceil(std::abs(m.step) / res)));
    for (int i = 1; i <= samples; ++i) {
      if (!checker_.fits(advance(p, m.curvature, m.step * i / samples))) return false;
    }
    return true;
  }
  [[nodiscard]] std::uint64_t key(const Pose2& p) const {
    const auto kx = static_cast<std::uint64_t>(
        static_cast<std::int64_t>(std::floor(p.x / config_.key_resolution_m)) + (1 << 20));
    const auto ky = static_cast<std::uint64_t>(
        static_cast<std::int64_t>(std::floor(p.y / config_.key_resolution_m)) + (1 << 20));
    const double turns = p.heading_rad / (2.0 * M_PI);
    const auto kh =
        static_cast<std::uint64_t>(std::floor((turns - std::floor(turns)) * config_.heading_keys)) %
        static_cast<std::uint64_t>(config_.heading_keys);
    return (kx << 40) | (ky << 16) | kh;
  }
  [[nodiscard]] double edge_cost(const Node& from, const Motion& m) const {
    double cost = std::abs(m.step) * (m.step < 0.0 ? config_.reverse_cost : 1.0);
    if (from.parent >= 0 && (from.step < 0.0) != (m.step < 0.0)) cost += config_.switch_cost_m;
    return cost;
  }
  [[nodiscard]] const std::vector<Motion>& motions() const { return motions_; }

 private:
  const FootprintChecker& checker_;
  PlannerConfig config_;
  std::vector<Motion> motions_;
};

std::vector<PathPose> sample_path(const FootprintChecker& checker, const std::vector<Node>& nodes,
                                  std::int32_t last, const Pose2& goal, bool append_goal) {
  std::vector<std::int32_t> chain;
  for (std::int32_t i = last; i >= 0; i = nodes[static_cast<std::size_t>(i)].parent)
    chain.push_back(i);
  std::reverse(chain.begin(), chain.end());
  const FloorGrid& grid = checker.grid();
  std::vector<PathPose> out;
  const auto emit = [&](const Pose2& p, bool reverse) {
    const Eigen::Vector2i c = grid.cell_of({p.x, p.y});
    const double z = grid.contains(c.x(), c.y()) ? grid.at(c.x(), c.y()).floor_z : 0.0;
    out.push_back({p.x, p.y, z, p.heading_rad, checker.clearance(p), reverse});
  };
  emit(nodes[static_cast<std::size_t>(chain.front())].pose, false);
  for (std::size_t j = 1; j < chain.size(); ++j) {
    const Node& parent = nodes[static_cast<std::size_t>(chain[j - 1])];
    const Node& node = nodes[static_cast<std::size_t>(chain[j])];
    const int samples =
        std::max(1, static_cast<int>(std::ceil(std::abs(node.step) / grid.resolution_m)));
    for (int i = 1; i <= samples; ++i) {
      emit(advance(parent.pose, node.curvature, node.step * i / samples), node.step < 0.0);
    }
  }
  if (append_goal) emit(goal, false);
  return out;
}

}  // namespace

void PlannerConfig::validate() const {
  if (!(key_resolution_m > 0.0) || heading_keys < 4 || heading_keys > 360 || !(min_step_m > 0.0) ||
      max_step_m < min_step_m || reverse_cost < 1.0 || switch_cost_m < 0.0 ||
      !(goal_tolerance_m > 0.0) || !(goal_heading_tolerance_deg > 0.0)) {
    throw InputError(
        "planner: invalid configuration (key resolution, heading keys 4..360, steps, costs >= 1, "
        "tolerances > 0)");
  }
}

const char* to_string(PlanStatus status) {
  switch (status) {
    case PlanStatus::kFound:
      return "found";
    case PlanStatus::kStartInfeasible:
      return "start infeasible";
    case PlanStatus::kGoalInfeasible:
      return "goal infeasible";
    case PlanStatus::kNoPath:
      return "no path";
  }
  return "?";
}

std::string describe_misfit(const FootprintChecker& checker, const Pose2& pose) {
  const FitResult fit = checker.check(pose);
  if (fit.fits) return "";
  const FloorGrid& grid = checker.grid();
  const Eigen::Vector2i centre = grid.cell_of({pose.x, pose.y});
  const Eigen::Vector2i cell =
      fit.blocking_cell.value_or(checker.blocking_cell(pose).value_or(centre));
  const Eigen::Vector2d xy = grid.center(cell.x(), cell.y());
  char text[200];
  if (!grid.contains(cell.x(), cell.y())) {
    std::snprintf(text, sizeof text, "footprint leaves the map near (%.2f, %.2f) m", xy.x(),
                  xy.y());
    return text;
  }
  const FloorCell& c = grid.at(cell.x(), cell.y());
  std::snprintf(text, sizeof text,
                "%s at (%.2f, %.2f) m (floor %.2f m, step %.2f m, slope %.1f deg, headroom %.2f m)",
                to_string(c.status), xy.x(), xy.y(), c.has_floor() ? c.floor_z : 0.0f, c.step_m,
                c.slope_deg, c.headroom_m);
  std::string out = text;
  if (c.status == CellStatus::kFeasible)
    out = "the footprint touches an infeasible cell (" + out + ")";
  return out;
}

PlanResult plan_path(const FootprintChecker& checker, const Pose2& start, const Pose2& goal,
                     PlannerConfig config) {
  config.validate();
  const auto t0 = std::chrono::steady_clock::now();
  PlanResult result;
  const auto finish = [&]() {
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return result;
  };
  if (const std::string why = describe_misfit(checker, start); !why.empty()) {
    result.status = PlanStatus::kStartInfeasible;
    result.reason = "the vehicle does not fit at the start: " + why;
    return finish();
  }
  if (const std::string why = describe_misfit(checker, goal); !why.empty()) {
    result.status = PlanStatus::kGoalInfeasible;
    result.reason = "the vehicle does not fit at the goal: " + why;
    return finish();
  }
  const Heuristic heuristic(checker.grid(), goal, config.key_resolution_m);
  const Search search(checker, config);
  std::vector<Node> nodes{{start, 0.0, -1, 0.0, 0.0}};
  std::unordered_map<std::uint64_t, double> best{{search.key(start), 0.0}};
  using Item = std::pair<double, std::int32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  open.push({heuristic.at(start), 0});
  const double heading_tolerance = config.goal_heading_tolerance_deg * M_PI / 180.0;
  while (!open.empty() && result.expansions < config.max_expansions) {
    const auto [f, index] = open.top();
    open.pop();
    const Node node = nodes[static_cast<std::size_t>(index)];
    if (node.g > best[search.key(node.pose)] + 1e-9) continue;
    ++result.expansions;
    const bool near_goal =
        std::hypot(node.pose.x - goal.x, node.pose.y - goal.y) <= config.goal_tolerance_m;
    if (near_goal &&
        std::abs(wrap(node.pose.heading_rad - goal.heading_rad)) <= heading_tolerance) {
      result.status = PlanStatus::kFound;
      result.path = sample_path(checker, nodes, index, goal, true);
      break;
    }
    for (const Motion& m : search.motions()) {
      const Pose2 next = advance(node.pose, m.curvature, m.step);
      const double h = heuristic.at(next);
      if (!std::isfinite(h)) continue;
      // The collision check (the costly part) only for a move that would improve its state.
      const double g = node.g + search.edge_cost(node, m);
      const std::uint64_t key = search.key(next);
      const auto known = best.find(key);
      if (known != best.end() && g >= known->second) continue;
      if (!search.arc_fits(node.pose, m)) continue;
      if (known != best.end()) {
        known->second = g;
      } else {
        best.emplace(key, g);
      }
      nodes.push_back({next, g, index, m.curvature, m.step});
      open.push({g + h, static_cast<std::int32_t>(nodes.size() - 1)});
    }
  }
  if (result.status != PlanStatus::kFound) {
    result.status = PlanStatus::kNoPath;
    result.reason =
        result.expansions >= config.max_expansions
            ? "search stopped after " + std::to_string(result.expansions) + " expansions"
            : "the goal is not connected to the start over the feasible set (" +
                  std::to_string(result.expansions) + " states explored)";
    return finish();
  }
  result.min_clearance_m = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < result.path.size(); ++i) {
    const PathPose& p = result.path[i];
    result.min_clearance_m = std::min(result.min_clearance_m, p.clearance_m);
    if (i > 0)
      result.length_m += std::hypot(p.x - result.path[i - 1].x, p.y - result.path[i - 1].y);
  }
  return finish();
}

ReachableRegion reachable_region(const FootprintChecker& checker, const Pose2& start,
                                 PlannerConfig config) {
  config.validate();
  const FloorGrid& grid = checker.grid();
  ReachableRegion region;
  region.cells.assign(grid.cells.size(), 0);
  if (!checker.fits(start)) return region;
  const Search search(checker, config);
  const auto mark = [&](const Pose2& p) {
    const Eigen::Vector2i c = grid.cell_of({p.x, p.y});
    if (!grid.contains(c.x(), c.y())) return;
    std::uint8_t& cell =
        region.cells[static_cast<std::size_t>(c.y()) * static_cast<std::size_t>(grid.nx) +
                     static_cast<std::size_t>(c.x())];
    region.reachable_cells += cell == 0;
    cell = 1;
  };
  std::vector<Pose2> frontier{start};
  std::unordered_map<std::uint64_t, bool> seen{{search.key(start), true}};
  mark(start);
  while (!frontier.empty() && region.expansions < config.max_expansions) {
    const Pose2 p = frontier.back();
    frontier.pop_back();
    ++region.expansions;
    for (const Motion& m : search.motions()) {
      const Pose2 next = advance(p, m.curvature, m.step);
      if (seen.contains(search.key(next)) || !search.arc_fits(p, m)) continue;
      seen.emplace(search.key(next), true);
      const double res = grid.resolution_m;
      const int samples = std::max(1, static_cast<int>(std::ceil(std::abs(m.step) / res)));
      for (int i = 1; i <= samples; ++i) mark(advance(p, m.curvature, m.step * i / samples));
      frontier.push_back(next);
    }
  }
  return region;
}

}  // namespace minemap::feasible
