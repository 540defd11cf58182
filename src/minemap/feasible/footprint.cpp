#include "minemap/feasible/footprint.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <string>

#include "minemap/core/error.hpp"
#include "minemap/feasible/edt.hpp"

namespace minemap::feasible {

namespace {

// Distances (m) from the centres of cells [x0, x1) x [y0, y1) to the nearest infeasible cell
// centre, cells beyond the grid counting as infeasible, capped at cap_cells; into distance
// (grid-sized). The transform runs over the box grown by the cap (one cell beyond the grid
// at most), which holds every infeasible cell within the cap.
void infeasible_distance(const FloorGrid& grid, std::int32_t cap_cells, int x0, int y0, int x1,
                         int y1, std::vector<float>& distance) {
  const int wx0 = std::max(x0 - cap_cells, -1), wy0 = std::max(y0 - cap_cells, -1);
  const int wx1 = std::min(x1 + cap_cells, grid.nx + 1),
            wy1 = std::min(y1 + cap_cells, grid.ny + 1);
  const int nx = wx1 - wx0, ny = wy1 - wy0;
  std::vector<std::int32_t> f(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), 0);
  const auto at = [&](int ix, int iy) {
    return static_cast<std::size_t>(iy - wy0) * static_cast<std::size_t>(nx) +
           static_cast<std::size_t>(ix - wx0);
  };
  tbb::parallel_for(wy0, wy1, [&](int iy) {
    for (int ix = wx0; ix < wx1; ++ix) {
      if (grid.status(ix, iy) == CellStatus::kFeasible) f[at(ix, iy)] = kFar;
    }
  });
  const std::int32_t cap = cap_cells * cap_cells;
  tbb::parallel_for(0, ny, [&](int y) {
    EnvelopeScratch s;
    squared_distance_1d(f.data() + static_cast<std::ptrdiff_t>(y) * nx,
                        static_cast<std::size_t>(nx), 1, cap, s);
  });
  tbb::parallel_for(0, nx, [&](int x) {
    EnvelopeScratch s;
    squared_distance_1d(f.data() + x, static_cast<std::size_t>(ny), nx, cap, s);
  });
  tbb::parallel_for(std::max(y0, 0), std::min(y1, grid.ny), [&](int iy) {
    for (int ix = std::max(x0, 0); ix < std::min(x1, grid.nx); ++ix) {
      const std::int32_t v = f[at(ix, iy)];
      distance[static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid.nx) +
               static_cast<std::size_t>(ix)] =
          static_cast<float>((v >= kFar ? cap_cells : std::sqrt(static_cast<double>(v))) *
                             grid.resolution_m);
    }
  });
}

}  // namespace

FootprintChecker::FootprintChecker(const FloorGrid& grid, const io::VehicleConfig& vehicle)
    : grid_(grid), vehicle_(vehicle) {
  vehicle_.validate();
  const double grow = grid.resolution_m * (std::sqrt(0.5) + kMapErrorCells);
  half_length_ = 0.5 * std::max(vehicle.length_m, vehicle.width_m) + vehicle.margin_m + grow;
  half_width_ = 0.5 * std::min(vehicle.length_m, vehicle.width_m) + vehicle.margin_m + grow;
  if (vehicle.width_m > vehicle.length_m) {
    throw InputError("vehicle: width " + std::to_string(vehicle.width_m) + " m exceeds length " +
                     std::to_string(vehicle.length_m) +
                     " m; give the length along the direction of travel");
  }
  circumradius_ = std::hypot(half_length_, half_width_);
  // Covering discs no more than one cell wider than the footprint.
  const double slack = grid.resolution_m;
  const double half_spacing =
      std::sqrt(std::pow(half_width_ + slack, 2) - half_width_ * half_width_);
  discs_ = std::max(1, static_cast<int>(std::ceil(half_length_ / half_spacing)));
  disc_radius_ = std::hypot(half_width_, half_length_ / discs_);
  // Exact up to the circumradius and two cells beyond: check() and heading_mask() read no
  // distance beyond it (a capped one only makes the accept test fall through to the exact one).
  cap_cells_ = static_cast<std::int32_t>(std::ceil(circumradius_ / grid.resolution_m)) + 2;
  rebuild();
}

void FootprintChecker::rebuild() {
  distance_.assign(grid_.cells.size(), 0.0f);
  infeasible_distance(grid_, cap_cells_, 0, 0, grid_.nx, grid_.ny, distance_);
  buckets_x_ = (grid_.nx + kBucketEdge - 1) / kBucketEdge;
  buckets_y_ = (grid_.ny + kBucketEdge - 1) / kBucketEdge;
  border_.assign(static_cast<std::size_t>(buckets_x_) * static_cast<std::size_t>(buckets_y_), {});
  fill_buckets(0, 0, buckets_x_ - 1, buckets_y_ - 1);
}

// Infeasible cells next to feasible ones, the ring just outside the grid included: a
// footprint whose centre cell is feasible and that holds an infeasible cell holds one of
// these (the footprint's cells are 8-connected). Buckets [bx0, bx1] x [by0, by1], emptied
// and filled in row order (the ring cells go to the buckets at the grid's edge).
void FootprintChecker::fill_buckets(int bx0, int by0, int bx1, int by1) {
  if (buckets_x_ == 0 || buckets_y_ == 0) return;
  for (int by = by0; by <= by1; ++by) {
    for (int bx = bx0; bx <= bx1; ++bx) {
      border_[static_cast<std::size_t>(by) * static_cast<std::size_t>(buckets_x_) +
              static_cast<std::size_t>(bx)]
          .clear();
    }
  }
  const int ylo = by0 == 0 ? -1 : by0 * kBucketEdge;
  const int yhi = by1 == buckets_y_ - 1 ? grid_.ny : (by1 + 1) * kBucketEdge - 1;
  const int xlo = bx0 == 0 ? -1 : bx0 * kBucketEdge;
  const int xhi = bx1 == buckets_x_ - 1 ? grid_.nx : (bx1 + 1) * kBucketEdge - 1;
  // Feasible cells mark their infeasible neighbours (few cells are feasible), then the
  // marks are read in row order.
  const int w = xhi - xlo + 1, h = yhi - ylo + 1;
  std::vector<std::uint8_t> marked(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);
  for (int iy = std::max(ylo - 1, 0); iy <= std::min(yhi + 1, grid_.ny - 1); ++iy) {
    for (int ix = std::max(xlo - 1, 0); ix <= std::min(xhi + 1, grid_.nx - 1); ++ix) {
      if (grid_.at(ix, iy).status != CellStatus::kFeasible) continue;
      for (int d = 0; d < 9; ++d) {
        const int x = ix + d % 3 - 1, y = iy + d / 3 - 1;
        if (x < xlo || x > xhi || y < ylo || y > yhi) continue;
        if (grid_.status(x, y) == CellStatus::kFeasible) continue;
        marked[static_cast<std::size_t>(y - ylo) * static_cast<std::size_t>(w) +
               static_cast<std::size_t>(x - xlo)] = 1;
      }
    }
  }
  for (int iy = ylo; iy <= yhi; ++iy) {
    for (int ix = xlo; ix <= xhi; ++ix) {
      if (marked[static_cast<std::size_t>(iy - ylo) * static_cast<std::size_t>(w) +
                 static_cast<std::size_t>(ix - xlo)] == 0) {
        continue;
      }
      const int bx = std::clamp(ix, 0, grid_.nx - 1) / kBucketEdge;
      const int by = std::clamp(iy, 0, grid_.ny - 1) / kBucketEdge;
      border_[static_cast<std::size_t>(by) * static_cast<std::size_t>(buckets_x_) +
              static_cast<std::size_t>(bx)]
          .emplace_back(ix, iy);
    }
  }
}

void FootprintChecker::grown(const Eigen::Vector2i& shift, int old_nx, int old_ny) {
  // The old grid's edge counted the cells beyond it as infeasible, as the new (unknown)
  // cells are: every old cell's distance stands, and the new cells are at 0.
  std::vector<float> moved(grid_.cells.size(), 0.0f);
  copy_shifted(distance_, old_nx, old_ny, moved, grid_.nx, shift);
  distance_ = std::move(moved);
  buckets_x_ = (grid_.nx + kBucketEdge - 1) / kBucketEdge;
  buckets_y_ = (grid_.ny + kBucketEdge - 1) / kBucketEdge;
  border_.assign(static_cast<std::size_t>(buckets_x_) * static_cast<std::size_t>(buckets_y_), {});
  fill_buckets(0, 0, buckets_x_ - 1, buckets_y_ - 1);
}

void FootprintChecker::update(std::span<const Eigen::Vector2i> status_changed) {
  if (status_changed.empty()) return;
  Eigen::Vector2i lo = status_changed.front(), hi = lo;
  for (const Eigen::Vector2i& c : status_changed) {
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  infeasible_distance(grid_, cap_cells_, lo.x() - cap_cells_, lo.y() - cap_cells_,
                      hi.x() + cap_cells_ + 1, hi.y() + cap_cells_ + 1, distance_);
  // A cell's border membership depends on its 3 x 3 neighbours.
  const auto bucket = [](int cell, int cells) {
    return std::clamp(cell, 0, cells - 1) / kBucketEdge;
  };
  fill_buckets(bucket(lo.x() - 1, grid_.nx), bucket(lo.y() - 1, grid_.ny),
               bucket(hi.x() + 1, grid_.nx), bucket(hi.y() + 1, grid_.ny));
}

double FootprintChecker::lower_bound(const Eigen::Vector2d& p) const {
  const Eigen::Vector2i c = grid_.cell_of(p);
  if (!grid_.contains(c.x(), c.y())) return 0.0;
  return distance_[index(c.x(), c.y())] - (p - grid_.center(c.x(), c.y())).norm();
}

double FootprintChecker::upper_bound(const Eigen::Vector2d& p) const {
  const Eigen::Vector2i c = grid_.cell_of(p);
  if (!grid_.contains(c.x(), c.y())) return 0.0;
  return distance_[index(c.x(), c.y())] + (p - grid_.center(c.x(), c.y())).norm();
}

std::optional<Eigen::Vector2i> FootprintChecker::exact_blocking(const Pose2& pose) const {
  const Eigen::Vector2d axis(std::cos(pose.heading_rad), std::sin(pose.heading_rad));
  const Eigen::Vector2d centre(pose.x, pose.y);
  const Eigen::Vector2i lo = grid_.cell_of(centre - Eigen::Vector2d::Constant(circumradius_));
  const Eigen::Vector2i hi = grid_.cell_of(centre + Eigen::Vector2d::Constant(circumradius_));
  const auto bucket = [](int cell, int cells) {
    return std::clamp(cell, 0, cells - 1) / kBucketEdge;
  };
  const int bx0 = bucket(lo.x(), grid_.nx), by0 = bucket(lo.y(), grid_.ny);
  const int bx1 = bucket(hi.x(), grid_.nx), by1 = bucket(hi.y(), grid_.ny);
  for (int by = by0; by <= by1; ++by) {
    for (int bx = bx0; bx <= bx1; ++bx) {
      for (const Eigen::Vector2i& cell :
           border_[static_cast<std::size_t>(by) * static_cast<std::size_t>(buckets_x_) +
                   static_cast<std::size_t>(bx)]) {
        const Eigen::Vector2d d = grid_.center(cell.x(), cell.y()) - centre;
        const double along = d.dot(axis), across = axis.x() * d.y() - axis.y() * d.x();
        if (std::abs(along) <= half_length_ && std::abs(across) <= half_width_) return cell;
      }
    }
  }
  return std::nullopt;
}

FitResult FootprintChecker::check(const Pose2& pose) const {
  const Eigen::Vector2d centre(pose.x, pose.y);
  const Eigen::Vector2i c = grid_.cell_of(centre);
  if (grid_.status(c.x(), c.y()) != CellStatus::kFeasible) return {false, c};
  if (lower_bound(centre) > circumradius_) return {true, std::nullopt};
  const Eigen::Vector2d axis(std::cos(pose.heading_rad), std::sin(pose.heading_rad));
  bool covered = true;
  for (int i = 0; i < discs_; ++i) {
    const double s = -half_length_ + (2 * i + 1) * half_length_ / discs_;
    const Eigen::Vector2d p = centre + s * axis;
    if (lower_bound(p) <= disc_radius_) covered = false;
    // An inscribed disc (radius half_width_) around a point of the axis holding an
    // infeasible cell centre proves a collision.
    const double inner = std::clamp(s, -(half_length_ - half_width_), half_length_ - half_width_);
    if (upper_bound(centre + inner * axis) < half_width_) {
      return {false, std::nullopt};
    }
  }
  if (covered) return {true, std::nullopt};
  const std::optional<Eigen::Vector2i> blocking = exact_blocking(pose);
  return {!blocking.has_value(), blocking};
}

std::optional<Eigen::Vector2i> FootprintChecker::blocking_cell(const Pose2& pose) const {
  const Eigen::Vector2i c = grid_.cell_of({pose.x, pose.y});
  if (grid_.status(c.x(), c.y()) != CellStatus::kFeasible) return c;
  return exact_blocking(pose);
}

double FootprintChecker::clearance(const Pose2& pose) const {
  // Exact against the infeasible cells bordering feasible ones (the nearest infeasible
  // cell to a body standing on feasible cells is one of them), searched to 2 m.
  constexpr double kReach = 2.0;
  const Eigen::Vector2d axis(std::cos(pose.heading_rad), std::sin(pose.heading_rad));
  const Eigen::Vector2d centre(pose.x, pose.y);
  const double hl = 0.5 * vehicle_.length_m, hw = 0.5 * vehicle_.width_m;
  const double reach = std::hypot(hl, hw) + kReach;
  const auto bucket = [](int cell, int cells) {
    return std::clamp(cell, 0, cells - 1) / kBucketEdge;
  };
  const Eigen::Vector2i lo = grid_.cell_of(centre - Eigen::Vector2d::Constant(reach));
  const Eigen::Vector2i hi = grid_.cell_of(centre + Eigen::Vector2d::Constant(reach));
  double best = kReach;
  for (int by = bucket(lo.y(), grid_.ny); by <= bucket(hi.y(), grid_.ny); ++by) {
    for (int bx = bucket(lo.x(), grid_.nx); bx <= bucket(hi.x(), grid_.nx); ++bx) {
      for (const Eigen::Vector2i& cell :
           border_[static_cast<std::size_t>(by) * static_cast<std::size_t>(buckets_x_) +
                   static_cast<std::size_t>(bx)]) {
        const Eigen::Vector2d d = grid_.center(cell.x(), cell.y()) - centre;
        const double along = std::max(0.0, std::abs(d.dot(axis)) - hl);
        const double across = std::max(0.0, std::abs(axis.x() * d.y() - axis.y() * d.x()) - hw);
        best = std::min(best, std::hypot(along, across));
      }
    }
  }
  return best;
}

int HeadingGrid::bin_of(double heading_rad) const {
  const double turns = heading_rad / (2.0 * M_PI);
  const double wrapped = turns - std::floor(turns);
  return static_cast<int>(std::lround(wrapped * bins)) % bins;
}

std::vector<std::size_t> HeadingGrid::cells_per_heading() const {
  std::vector<std::size_t> n(static_cast<std::size_t>(bins), 0);
  for (std::uint32_t m : masks) {
    for (int k = 0; k < bins; ++k) n[static_cast<std::size_t>(k)] += (m >> k) & 1u;
  }
  return n;
}

std::size_t HeadingGrid::cells_with_any_heading() const {
  return static_cast<std::size_t>(
      std::count_if(masks.begin(), masks.end(), [](std::uint32_t m) { return m != 0; }));
}

std::uint32_t heading_mask(const FootprintChecker& checker, int bins, int ix, int iy) {
  const FloorGrid& grid = checker.grid();
  if (grid.at(ix, iy).status != CellStatus::kFeasible) return 0;
  // Every heading at once: an infeasible cell centre within the half width of the centre is
  // inside the footprint at any heading (as exact_blocking counts it; the margin keeps float
  // rounding of the distance on the safe side); none within the circumradius, at none.
  const double d = checker.cell_distance(ix, iy);
  if (d <= checker.half_width() - 1e-4) return 0;
  const std::uint32_t all = bins == 32 ? ~0u : (1u << bins) - 1u;
  if (d > checker.circumradius() + 1e-4) return all;
  const Eigen::Vector2d c = grid.center(ix, iy);
  // The footprint is symmetric: heading k and k + bins / 2 cover the same cells.
  const int distinct = bins % 2 == 0 ? bins / 2 : bins;
  std::uint32_t mask = 0;
  for (int k = 0; k < distinct; ++k) {
    if (!checker.fits({c.x(), c.y(), 2.0 * M_PI * k / bins})) continue;
    mask |= 1u << k;
    if (distinct < bins) mask |= 1u << (k + distinct);
  }
  return mask;
}

HeadingGrid compute_heading_grid(const FootprintChecker& checker, int bins) {
  if (bins < 1 || bins > 32) {
    throw InputError("feasible: heading bins " + std::to_string(bins) + " must be in [1, 32]");
  }
  const FloorGrid& grid = checker.grid();
  HeadingGrid out;
  out.bins = bins;
  out.masks.assign(grid.cells.size(), 0);
  tbb::parallel_for(0, grid.ny, [&](int iy) {
    for (int ix = 0; ix < grid.nx; ++ix) {
      out.masks[static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid.nx) +
                static_cast<std::size_t>(ix)] = heading_mask(checker, bins, ix, iy);
    }
  });
  return out;
}

}  // namespace minemap::feasible
