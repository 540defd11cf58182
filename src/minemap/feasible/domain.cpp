#include "minemap/feasible/domain.hpp"

#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <sstream>

namespace minemap::feasible {

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

FeasibleDomain::FeasibleDomain(const occupancy::OccupancyMap& map, const io::VehicleConfig& vehicle,
                               DomainConfig config)
    : config_(config), builder_(vehicle, config.floor) {
  const auto t0 = std::chrono::steady_clock::now();
  floor_ = std::make_unique<FloorGrid>(builder_.build(map));
  checker_ = std::make_unique<FootprintChecker>(*floor_, vehicle);
  floor_seconds_ = seconds_since(t0);
  const auto t1 = std::chrono::steady_clock::now();
  headings_ = compute_heading_grid(*checker_, config.heading_bins);
  headings_seconds_ = seconds_since(t1);
}

FeasibleDomain::Update FeasibleDomain::update(const occupancy::OccupancyMap& map,
                                              std::span<const occupancy::VoxelKey> changed) {
  const int old_nx = floor_->nx, old_ny = floor_->ny;
  const auto t0 = std::chrono::steady_clock::now();
  const FloorBuilder::Update f = builder_.update(map, changed, *floor_);
  Update u;
  u.floor_s = seconds_since(t0);
  const auto t1 = std::chrono::steady_clock::now();
  u.tiles_scanned = f.tiles_scanned;
  u.tiles_classified = f.tiles_classified;
  u.status_changes = f.status_changed.size();
  u.grew = f.grew;
  const FloorGrid& g = *floor_;
  if (f.grew) {
    checker_->grown(f.shift, old_nx, old_ny);
    std::vector<std::uint32_t> masks(g.cells.size(), 0);
    copy_shifted(headings_.masks, old_nx, old_ny, masks, g.nx, f.shift);
    headings_.masks = std::move(masks);
  }
  checker_->update(f.status_changed);
  u.checker_s = seconds_since(t1);
  const auto t2 = std::chrono::steady_clock::now();
  // A pose's fit depends on the statuses of the cells within the footprint's circumradius
  // of its centre: redo the cells that near a changed one, tile by tile.
  const int reach = static_cast<int>(std::ceil(checker_->circumradius() / g.resolution_m)) + 1;
  const int ntx = g.nx / 8, nty = g.ny / 8;
  std::vector<std::uint8_t> in(static_cast<std::size_t>(ntx) * static_cast<std::size_t>(nty), 0);
  std::vector<int> tiles;
  for (const Eigen::Vector2i& c : f.status_changed) {
    for (int ty = std::max(0, (c.y() - reach) / 8); ty <= std::min(nty - 1, (c.y() + reach) / 8);
         ++ty) {
      for (int tx = std::max(0, (c.x() - reach) / 8); tx <= std::min(ntx - 1, (c.x() + reach) / 8);
           ++tx) {
        const int t = ty * ntx + tx;
        if (in[static_cast<std::size_t>(t)] != 0) continue;
        in[static_cast<std::size_t>(t)] = 1;
        tiles.push_back(t);
      }
    }
  }
  u.masks_recomputed = tiles.size() * 64;
  tbb::parallel_for(std::size_t{0}, tiles.size(), [&](std::size_t i) {
    const int tx = tiles[i] % ntx, ty = tiles[i] / ntx;
    for (int j = 0; j < 64; ++j) {
      const int ix = tx * 8 + (j & 7), iy = ty * 8 + (j >> 3);
      headings_.masks[static_cast<std::size_t>(iy) * static_cast<std::size_t>(g.nx) +
                      static_cast<std::size_t>(ix)] =
          heading_mask(*checker_, headings_.bins, ix, iy);
    }
  });
  u.headings_s = seconds_since(t2);
  return u;
}

nlohmann::json FeasibleDomain::summary() const {
  const FloorGrid& g = *floor_;
  nlohmann::json status;
  const auto counts = g.counts();
  for (int s = 0; s < kCellStatusCount; ++s) {
    status[to_string(static_cast<CellStatus>(s))] = counts[static_cast<std::size_t>(s)];
  }
  const double cell_area = g.resolution_m * g.resolution_m;
  const std::size_t any = headings_.cells_with_any_heading();
  const io::VehicleConfig& v = vehicle();
  return {{"vehicle",
           {{"name", v.name},
            {"length_m", v.length_m},
            {"width_m", v.width_m},
            {"height_m", v.height_m},
            {"margin_m", v.margin_m},
            {"ground_clearance_m", v.ground_clearance_m},
            {"max_slope_deg", v.max_slope_deg},
            {"max_step_m", v.max_step_m},
            {"min_turning_radius_m", v.min_turning_radius_m}}},
          {"grid",
           {{"resolution_m", g.resolution_m},
            {"origin_m", {g.x0 * g.resolution_m, g.y0 * g.resolution_m}},
            {"cells", {g.nx, g.ny}}}},
          {"unknown_is_free", config_.floor.unknown_is_free},
          {"floor_cells", status},
          {"floor_feasible_area_m2", counts[0] * cell_area},
          {"heading_bins", headings_.bins},
          {"cells_per_heading", headings_.cells_per_heading()},
          {"vehicle_feasible_cells", any},
          {"vehicle_feasible_area_m2", static_cast<double>(any) * cell_area},
          {"floor_seconds", floor_seconds_},
          {"headings_seconds", headings_seconds_}};
}

nlohmann::json to_json(const PlanResult& plan) {
  nlohmann::json poses = nlohmann::json::array();
  for (const PathPose& p : plan.path) {
    poses.push_back({{"x", p.x},
                     {"y", p.y},
                     {"z", p.z},
                     {"heading_deg", p.heading_rad * 180.0 / M_PI},
                     {"clearance_m", p.clearance_m},
                     {"reverse", p.reverse}});
  }
  nlohmann::json j = {{"status", to_string(plan.status)},
                      {"found", plan.status == PlanStatus::kFound},
                      {"expansions", plan.expansions},
                      {"seconds", plan.seconds},
                      {"poses", poses}};
  if (plan.status == PlanStatus::kFound) {
    j["length_m"] = plan.length_m;
    j["min_clearance_m"] = plan.min_clearance_m;
  } else {
    j["reason"] = plan.reason;
  }
  return j;
}

std::string to_csv(const PlanResult& plan) {
  std::ostringstream out;
  out << "x,y,z,heading_deg,clearance_m,reverse\n";
  out.precision(6);
  for (const PathPose& p : plan.path) {
    out << std::fixed << p.x << ',' << p.y << ',' << p.z << ',' << p.heading_rad * 180.0 / M_PI
        << ',' << p.clearance_m << ',' << (p.reverse ? 1 : 0) << '\n';
  }
  return out.str();
}

}  // namespace minemap::feasible
