#include "minemap/feasible/truth.hpp"

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <Eigen/Dense>
#include <cmath>

namespace minemap::feasible {

TruthColumns sample_truth_columns(const WorldProbe& world, const Eigen::AlignedBox2d& xy,
                                  double probe_z, double resolution_m) {
  TruthColumns t;
  t.resolution_m = resolution_m;
  t.origin = xy.min();
  t.nx = static_cast<int>(std::ceil(xy.sizes().x() / resolution_m)) + 1;
  t.ny = static_cast<int>(std::ceil(xy.sizes().y() / resolution_m)) + 1;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  t.floor.assign(static_cast<std::size_t>(t.nx) * static_cast<std::size_t>(t.ny), nan);
  t.ceiling.assign(t.floor.size(), nan);
  tbb::parallel_for(0, t.ny, [&](int iy) {
    for (int ix = 0; ix < t.nx; ++ix) {
      const Eigen::Vector3d probe(t.origin.x() + ix * resolution_m,
                                  t.origin.y() + iy * resolution_m, probe_z);
      if (world.distance(probe) <= 0.0) continue;
      const double down = world.cast(probe, -Eigen::Vector3d::UnitZ());
      if (!std::isfinite(down)) continue;
      const double floor = probe_z - down;
      const double up = world.cast({probe.x(), probe.y(), floor + 1e-4}, Eigen::Vector3d::UnitZ());
      t.floor[t.index(ix, iy)] = static_cast<float>(floor);
      t.ceiling[t.index(ix, iy)] = static_cast<float>(std::isfinite(up) ? floor + 1e-4 + up : 1e9);
    }
  });
  return t;
}

const char* truth_misfit(const TruthColumns& t, const io::VehicleConfig& v, const Pose2& pose) {
  const double hl = 0.5 * v.length_m + v.margin_m, hw = 0.5 * v.width_m + v.margin_m;
  const Eigen::Vector2d axis(std::cos(pose.heading_rad), std::sin(pose.heading_rad));
  const double r = std::hypot(hl, hw);
  const int x0 = static_cast<int>(std::floor((pose.x - r - t.origin.x()) / t.resolution_m));
  const int y0 = static_cast<int>(std::floor((pose.y - r - t.origin.y()) / t.resolution_m));
  const int x1 = static_cast<int>(std::ceil((pose.x + r - t.origin.x()) / t.resolution_m));
  const int y1 = static_cast<int>(std::ceil((pose.y + r - t.origin.y()) / t.resolution_m));

  struct Column {
    double dx, dy;
    float floor, ceiling;
    int ix, iy;
  };
  std::vector<Column> columns;
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (int iy = y0; iy <= y1; ++iy) {
    for (int ix = x0; ix <= x1; ++ix) {
      const Eigen::Vector2d d =
          t.origin + t.resolution_m * Eigen::Vector2d(ix, iy) - Eigen::Vector2d(pose.x, pose.y);
      if (std::abs(d.dot(axis)) > hl || std::abs(axis.x() * d.y() - axis.y() * d.x()) > hw)
        continue;
      if (ix < 0 || iy < 0 || ix >= t.nx || iy >= t.ny) return "outside the sampled world";
      const float f = t.floor[t.index(ix, iy)];
      if (std::isnan(f)) return "no floor";  // rock, inside an obstacle, or no floor
      columns.push_back({d.x(), d.y(), f, t.ceiling[t.index(ix, iy)], ix, iy});
      const Eigen::Vector3d a(d.x(), d.y(), 1.0);
      ata += a * a.transpose();
      atb += a * static_cast<double>(f);
    }
  }
  if (columns.size() < 3) return "no floor";
  const Eigen::Vector3d plane = ata.ldlt().solve(atb);
  if (std::atan(std::hypot(plane.x(), plane.y())) * 180.0 / M_PI > v.max_slope_deg) return "slope";
  for (const Column& c : columns) {
    const double base = plane.x() * c.dx + plane.y() * c.dy + plane.z();
    if (c.floor > base + v.ground_clearance_m) return "body hits the floor";
    if (c.ceiling < base + v.height_m + v.margin_m) return "body hits overhead";
    for (const auto& [ox, oy] : {std::pair{1, 0}, std::pair{0, 1}}) {
      if (c.ix + ox > x1 || c.iy + oy > y1 || c.ix + ox >= t.nx || c.iy + oy >= t.ny) continue;
      const float n = t.floor[t.index(c.ix + ox, c.iy + oy)];
      if (!std::isnan(n) && std::abs(n - c.floor) > v.max_step_m) return "step";
    }
  }
  return nullptr;
}

bool truth_fits(const TruthColumns& t, const io::VehicleConfig& v, const Pose2& pose) {
  return truth_misfit(t, v, pose) == nullptr;
}

namespace {

// A grid whose feasible cells are the observed ones: its footprint test tells whether the
// map saw everything under a pose.
FloorGrid observed_grid(const FloorGrid& grid) {
  FloorGrid out = grid;
  for (FloorCell& c : out.cells) {
    c.status = c.status == CellStatus::kUnknown ? CellStatus::kUnknown : CellStatus::kFeasible;
  }
  return out;
}

}  // namespace

FeasibleScore score_feasible(const FeasibleDomain& domain, const TruthColumns& truth,
                             int cell_stride) {
  const FloorGrid& grid = domain.floor();
  const HeadingGrid& headings = domain.headings();
  const FloorGrid observed = observed_grid(grid);
  const FootprintChecker seen(observed, domain.vehicle());
  const int stride = std::max(1, cell_stride);
  const int rows = (grid.ny + stride - 1) / stride;
  return tbb::parallel_reduce(
      tbb::blocked_range<int>(0, rows), FeasibleScore{},
      [&](const tbb::blocked_range<int>& r, FeasibleScore s) {
        for (int row = r.begin(); row < r.end(); ++row) {
          const int iy = row * stride;
          for (int ix = 0; ix < grid.nx; ix += stride) {
            const std::uint32_t mask =
                headings.masks[static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid.nx) +
                               static_cast<std::size_t>(ix)];
            if (observed.at(ix, iy).status != CellStatus::kFeasible) continue;
            const Eigen::Vector2d c = grid.center(ix, iy);
            for (int k = 0; k < headings.bins; ++k) {
              const Pose2 pose{c.x(), c.y(), headings.heading(k)};
              const bool map_fits = (mask >> k) & 1u;
              const bool fully_seen = seen.fits(pose);
              if (!map_fits && !fully_seen) continue;
              ++s.poses;
              const char* misfit = truth_misfit(truth, domain.vehicle(), pose);
              const bool fits = misfit == nullptr;
              s.map_feasible += map_fits;
              s.false_feasible += map_fits && !fits;
              if (map_fits && !fits &&
                  s.false_feasible_examples.size() < FeasibleScore::kMaxExamples) {
                s.false_feasible_examples.push_back({pose, misfit});
              }
              if (fits && fully_seen) {
                ++s.truth_feasible;
                s.recalled += map_fits;
              }
            }
          }
        }
        return s;
      },
      [](FeasibleScore a, const FeasibleScore& b) {
        a.poses += b.poses;
        a.map_feasible += b.map_feasible;
        a.false_feasible += b.false_feasible;
        a.truth_feasible += b.truth_feasible;
        a.recalled += b.recalled;
        for (const FalseFeasiblePose& e : b.false_feasible_examples) {
          if (a.false_feasible_examples.size() < FeasibleScore::kMaxExamples)
            a.false_feasible_examples.push_back(e);
        }
        return a;
      });
}

std::size_t poses_in_collision(const TruthColumns& truth, const io::VehicleConfig& vehicle,
                               const std::vector<PathPose>& path) {
  std::size_t n = 0;
  for (const PathPose& p : path) n += !truth_fits(truth, vehicle, {p.x, p.y, p.heading_rad});
  return n;
}

}  // namespace minemap::feasible
