#pragma once
// The feasible domain of one vehicle in one map: the floor grid, the footprint test and
// the headings that fit at every cell, built together; the entry point of `minemap
// feasible` and of the pipeline.

#include <memory>
#include <nlohmann/json.hpp>
#include <span>

#include "minemap/feasible/footprint.hpp"
#include "minemap/feasible/planner.hpp"

namespace minemap::feasible {

struct DomainConfig {
  FloorConfig floor;
  int heading_bins = 16;
};

class FeasibleDomain {
 public:
  // Throws InputError for a bad vehicle or config.
  FeasibleDomain(const occupancy::OccupancyMap& map, const io::VehicleConfig& vehicle,
                 DomainConfig config = {});

  [[nodiscard]] const FloorGrid& floor() const { return *floor_; }
  [[nodiscard]] const FootprintChecker& checker() const { return *checker_; }
  [[nodiscard]] const HeadingGrid& headings() const { return headings_; }
  [[nodiscard]] const io::VehicleConfig& vehicle() const { return checker_->vehicle(); }
  [[nodiscard]] const DomainConfig& config() const { return config_; }
  [[nodiscard]] double floor_seconds() const { return floor_seconds_; }
  [[nodiscard]] double headings_seconds() const { return headings_seconds_; }

  // Grid size, cells per status and per heading, feasible area, timings.
  [[nodiscard]] nlohmann::json summary() const;

  struct Update {
    std::size_t tiles_scanned = 0, tiles_classified = 0;  // floor tiles of 8 x 8 cells
    std::size_t status_changes = 0;                       // floor cells whose status changed
    std::size_t masks_recomputed = 0;                     // cells whose headings were redone
    bool grew = false;  // the grid grew (its cells, distances and headings were moved)
    // Wall time of the floor grid's update, the footprint checker's and the headings'.
    double floor_s = 0.0, checker_s = 0.0, headings_s = 0.0;
  };
  // From the voxels whose state changed (OccupancyMap::take_changes) of the map this domain
  // was built from: the same floor grid and headings as a new build, on a grid that grows
  // with slack (cells beyond the map are unknown, as beyond a grid's edge).
  Update update(const occupancy::OccupancyMap& map, std::span<const occupancy::VoxelKey> changed);

 private:
  DomainConfig config_;
  FloorBuilder builder_;
  std::unique_ptr<FloorGrid> floor_;
  std::unique_ptr<FootprintChecker> checker_;
  HeadingGrid headings_;
  double floor_seconds_ = 0.0, headings_seconds_ = 0.0;
};

// A path as JSON (status, reason, length, clearance, poses) and as CSV (x,y,z,heading_deg,
// clearance_m,reverse), for files.
[[nodiscard]] nlohmann::json to_json(const PlanResult& plan);
[[nodiscard]] std::string to_csv(const PlanResult& plan);

}  // namespace minemap::feasible
