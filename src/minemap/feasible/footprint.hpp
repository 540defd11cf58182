#pragma once
// Does the vehicle fit at a pose? Its footprint is the rectangle of its length and width
// plus the margin on every side, grown by half a cell's diagonal so that every cell the
// rectangle touches counts, and by half a cell for the map's error; the vehicle fits when every
// cell of the footprint is a feasible floor cell (supported, no step, slope or missing headroom:
// the body's box plus margin is then free above each cell's floor).
//
// Speed: a 2-D Euclidean distance field of the infeasible cells accepts a pose when a row
// of discs covering the footprint is clear, and rejects it when a disc inscribed in the
// footprint holds an infeasible cell; the few poses in between are checked exactly
// against the infeasible cells bordering feasible ones.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "minemap/feasible/floor_grid.hpp"

namespace minemap::feasible {

// The footprint grows by half a cell's diagonal (every cell it touches) and by this share of
// a cell more: a surface can lie anywhere in its voxel, and a thin one (a cable along the
// wall) is sometimes carved free in the voxel next to the one that holds it.
inline constexpr double kMapErrorCells = 0.5;

struct Pose2 {
  double x = 0.0, y = 0.0, heading_rad = 0.0;  // heading: the vehicle's forward axis from +x
};

struct FitResult {
  bool fits = false;
  std::optional<Eigen::Vector2i> blocking_cell;  // an infeasible footprint cell, when found
};

class FootprintChecker {
 public:
  FootprintChecker(const FloorGrid& grid, const io::VehicleConfig& vehicle);

  [[nodiscard]] FitResult check(const Pose2& pose) const;
  [[nodiscard]] bool fits(const Pose2& pose) const { return check(pose).fits; }
  // An infeasible cell of the footprint (exact search), for messages; nullopt if it fits.
  [[nodiscard]] std::optional<Eigen::Vector2i> blocking_cell(const Pose2& pose) const;
  // Distance from the vehicle's body (without margin) to the centre of the nearest
  // infeasible cell, up to 2 m.
  [[nodiscard]] double clearance(const Pose2& pose) const;
  // Metres from a cell's centre to the nearest infeasible cell's centre (capped).
  [[nodiscard]] float cell_distance(int ix, int iy) const {
    return grid_.contains(ix, iy) ? distance_[index(ix, iy)] : 0.0f;
  }
  [[nodiscard]] const FloorGrid& grid() const { return grid_; }
  [[nodiscard]] const io::VehicleConfig& vehicle() const { return vehicle_; }
  // The radius around a pose's centre within which cells decide whether it fits.
  [[nodiscard]] double circumradius() const { return circumradius_; }
  // Half the footprint's width (grown): an infeasible cell centre this near a pose's centre
  // lies inside the footprint at every heading.
  [[nodiscard]] double half_width() const { return half_width_; }

  // After the grid's cells changed status: redoes the distances and border cells around
  // them.
  void update(std::span<const Eigen::Vector2i> status_changed);
  // After the grid grew (FloorBuilder::update: old cell (ix, iy) is now (ix, iy) + shift,
  // the new cells unknown), before update() with the status changes.
  void grown(const Eigen::Vector2i& shift, int old_nx, int old_ny);

 private:
  [[nodiscard]] std::size_t index(int ix, int iy) const {
    return static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid_.nx) +
           static_cast<std::size_t>(ix);
  }
  // Bounds of the distance at a point from the nearest cell centre's value.
  [[nodiscard]] double lower_bound(const Eigen::Vector2d& p) const;
  [[nodiscard]] double upper_bound(const Eigen::Vector2d& p) const;
  [[nodiscard]] std::optional<Eigen::Vector2i> exact_blocking(const Pose2& pose) const;

  void rebuild();  // the distances and border buckets of the whole grid
  void fill_buckets(int bx0, int by0, int bx1, int by1);

  const FloorGrid& grid_;
  io::VehicleConfig vehicle_;
  std::int32_t cap_cells_ = 1;                   // of distance_
  double half_length_ = 0.0, half_width_ = 0.0;  // the footprint's, grown
  double circumradius_ = 0.0;
  int discs_ = 1;
  double disc_radius_ = 0.0;  // covering discs of the footprint
  std::vector<float> distance_;
  static constexpr int kBucketEdge = 32;  // cells
  int buckets_x_ = 0, buckets_y_ = 0;
  std::vector<std::vector<Eigen::Vector2i>> border_;  // infeasible cells next to feasible ones
};

// Which headings fit at every feasible cell's centre: bit k of mask is heading 2 pi k / bins.
struct HeadingGrid {
  int bins = 16;
  std::vector<std::uint32_t> masks;  // per cell of the floor grid, x fastest
  [[nodiscard]] double heading(int bin) const { return 2.0 * M_PI * bin / bins; }
  [[nodiscard]] int bin_of(double heading_rad) const;
  [[nodiscard]] std::vector<std::size_t> cells_per_heading() const;
  [[nodiscard]] std::size_t cells_with_any_heading() const;
};

// Throws InputError unless 1 <= bins <= 32.
[[nodiscard]] HeadingGrid compute_heading_grid(const FootprintChecker& checker, int bins = 16);
// The headings that fit at one cell's centre (0 unless the cell is feasible).
[[nodiscard]] std::uint32_t heading_mask(const FootprintChecker& checker, int bins, int ix, int iy);

}  // namespace minemap::feasible
