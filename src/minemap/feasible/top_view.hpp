#pragma once
// Pictures and planner files of the feasible domain: a top view a mining engineer reads
// (rock, unknown, floor by reason, the vehicle's feasible and reachable region, a path, a
// scale bar and a legend), the ROS map_server pair (.pgm + .yaml), and a distance slice.

#include <filesystem>
#include <optional>
#include <opencv2/core.hpp>
#include <vector>

#include "minemap/feasible/distance_field.hpp"
#include "minemap/feasible/footprint.hpp"
#include "minemap/feasible/planner.hpp"

namespace minemap::feasible {

struct TopViewLayers {
  const HeadingGrid* headings = nullptr;             // feasible for the vehicle (any heading)
  const std::vector<std::uint8_t>* reachable = nullptr;  // per floor cell
  const std::vector<PathPose>* path = nullptr;
  std::optional<Pose2> start, goal;
};

// BGR image, one pixel per cell (at least 2 for small maps), +y up.
[[nodiscard]] cv::Mat render_top_view(const FloorGrid& grid, const TopViewLayers& layers,
                                      const std::string& title);

// ROS map_server: feasible floor cells free (254), infeasible occupied (0), unknown 205;
// the .yaml names the image, resolution and origin. Both written atomically.
void write_map_server(const std::filesystem::path& pgm, const std::filesystem::path& yaml,
                      const FloorGrid& grid);

// Distances of the field on the horizontal slice through z (colour ramp, obstacles black,
// unheld voxels grey), with a scale bar.
[[nodiscard]] cv::Mat render_distance_slice(const DistanceField& field, double z_m);

}  // namespace minemap::feasible
