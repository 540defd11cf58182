#pragma once
// Top-view pictures of an occupancy map for the run's report: a horizontal slice at a
// height, each pixel one voxel (free light, occupied dark, unknown grey), with the
// trajectory drawn over it and a scale bar.

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>

#include "minemap/occupancy/occupancy_map.hpp"

namespace minemap::pipeline {

// The horizontal extent of the map's known blocks.
[[nodiscard]] Eigen::AlignedBox2d map_extent(const occupancy::OccupancyMap& map);

// BGR image of the slice through z_m over the extent (+y up), at most max_pixels wide.
[[nodiscard]] cv::Mat render_occupancy_slice(const occupancy::OccupancyMap& map, double z_m,
                                             const Eigen::AlignedBox2d& extent,
                                             const Trajectory& trajectory, const std::string& title,
                                             int max_pixels = 1600);

[[nodiscard]] std::vector<unsigned char> png_bytes(const cv::Mat& image);

}  // namespace minemap::pipeline
