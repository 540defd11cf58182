#pragma once
// What a run is scored against, and the scores: the recording's ground-truth trajectory
// (groundtruth.txt) and, for a minemap sim roadway, its exact world (regenerated from
// metadata.json's roadway_config).

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "minemap/geometry/point_cloud.hpp"
#include "minemap/occupancy/occupancy_map.hpp"
#include "minemap/pipeline/dense_map.hpp"
#include "minemap/sim/roadway.hpp"

namespace minemap::pipeline {

struct RunTruth {
  Trajectory groundtruth;  // empty: none
  std::optional<sim::Roadway> roadway;
  [[nodiscard]] bool has_world() const { return roadway.has_value(); }
};

[[nodiscard]] RunTruth load_run_truth(const std::filesystem::path& dataset,
                                      const std::optional<Trajectory>& groundtruth);

struct TrajectoryScores {
  nlohmann::json json;  // APE (SE(3)-aligned and from the start pose), RPE over 1 m
  std::vector<Eigen::Vector2d> ape_over_time;
};
[[nodiscard]] TrajectoryScores score_trajectory(const Trajectory& groundtruth,
                                                const Trajectory& estimate);

// Dense accuracy (mean distance of map points to the true surface) and completeness (share
// of the observed true surface within completeness_m of a map point). The observed true
// surface: the keyframes' own clouds placed with the true poses; on a simulated world only
// its points on the surface (within 2 cm), and distances to the world's surface. Without a
// world, distances are to that reference cloud.
[[nodiscard]] nlohmann::json score_dense(const RunTruth& truth, const DenseMap& dense,
                                         const PointCloud& map_cloud, double completeness_m = 0.05);

// Ground-truth solid called free, phantom obstacles (needs the world).
[[nodiscard]] nlohmann::json score_map(const RunTruth& truth, const occupancy::OccupancyMap& map);

}  // namespace minemap::pipeline
