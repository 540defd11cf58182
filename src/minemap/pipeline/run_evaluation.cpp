#include "minemap/pipeline/run_evaluation.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <cmath>

#include "minemap/cloud/nearest_neighbors.hpp"
#include "minemap/core/error.hpp"
#include "minemap/eval/map_metrics.hpp"
#include "minemap/eval/trajectory_metrics.hpp"
#include "minemap/sim/recording.hpp"

namespace minemap::pipeline {

RunTruth load_run_truth(const std::filesystem::path& dataset,
                        const std::optional<Trajectory>& groundtruth) {
  RunTruth truth;
  if (groundtruth) truth.groundtruth = *groundtruth;
  if (const std::optional<sim::RoadwayConfig> config = sim::recorded_roadway_config(dataset)) {
    truth.roadway = sim::generate_roadway(*config);
  }
  return truth;
}

namespace {

nlohmann::json statistics_json(const eval::PoseErrorResult& r) {
  return {{"rmse", r.statistics.rmse}, {"mean", r.statistics.mean}, {"median", r.statistics.median},
          {"std", r.statistics.std},   {"max", r.statistics.max},   {"pairs", r.statistics.pairs}};
}

}  // namespace

TrajectoryScores score_trajectory(const Trajectory& groundtruth, const Trajectory& estimate) {
  TrajectoryScores scores;
  const eval::AssociationConfig association{};
  const eval::PoseErrorResult aligned =
      eval::compute_ape(groundtruth, estimate,
                        {association, eval::Alignment::kSe3, -1, eval::PoseRelation::kTranslation});
  const eval::PoseErrorResult from_start = eval::compute_ape(
      groundtruth, estimate,
      {association, eval::Alignment::kNone, -1, eval::PoseRelation::kTranslation});
  scores.json["ape_se3_m"] = statistics_json(aligned);
  scores.json["ape_from_start_pose_m"] = statistics_json(from_start);
  for (std::size_t i = 0; i < from_start.errors.size(); ++i) {
    scores.ape_over_time.emplace_back(from_start.timestamps_s[i], from_start.errors[i]);
  }
  eval::RpeConfig rpe;
  rpe.delta = 1.0;
  rpe.delta_unit = eval::DeltaUnit::kMeters;
  rpe.all_pairs = true;
  try {
    scores.json["rpe_1m_translation_m"] =
        statistics_json(eval::compute_rpe(groundtruth, estimate, rpe));
    rpe.relation = eval::PoseRelation::kRotationAngleDeg;
    scores.json["rpe_1m_rotation_deg"] =
        statistics_json(eval::compute_rpe(groundtruth, estimate, rpe));
  } catch (const InputError& e) {
    scores.json["rpe_1m_translation_m"] = {{"error", e.what()}};  // a path shorter than 1 m
  }
  return scores;
}

nlohmann::json score_dense(const RunTruth& truth, const DenseMap& dense,
                           const PointCloud& map_cloud, double completeness_m) {
  if (truth.groundtruth.empty() || map_cloud.empty()) return nullptr;
  PointCloud reference =
      dense.assemble_at([&](double t) { return pose_at(truth.groundtruth, t, 0.02); });
  const sim::World* world = truth.roadway ? &truth.roadway->world : nullptr;
  if (world) {
    std::erase_if(reference.points, [&](const Eigen::Vector3f& p) {
      return std::abs(world->distance(p.cast<double>())) > 0.02;
    });
    reference.colors.clear();
  }
  if (reference.empty()) return nullptr;
  const cloud::NearestNeighbors reference_index(reference.points);
  const cloud::NearestNeighbors map_index(map_cloud.points);
  const auto sum = [](const tbb::blocked_range<std::size_t>& r, double s, const auto& f) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) s += f(i);
    return s;
  };
  const double distance_sum = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, map_cloud.size()), 0.0,
      [&](const auto& r, double s) {
        return sum(r, s, [&](std::size_t i) {
          const Eigen::Vector3f& p = map_cloud.points[i];
          return world ? std::abs(world->distance(p.cast<double>()))
                       : static_cast<double>(reference_index.nearest_distance(p));
        });
      },
      std::plus<>());
  const double covered = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, reference.size()), 0.0,
      [&](const auto& r, double s) {
        return sum(r, s, [&](std::size_t i) {
          return map_index.nearest_distance(reference.points[i]) <= completeness_m ? 1.0 : 0.0;
        });
      },
      std::plus<>());
  return {{"accuracy_mean_m", distance_sum / static_cast<double>(map_cloud.size())},
          {"accuracy_against", world ? "true surface" : "keyframe clouds at true poses"},
          {"completeness", covered / static_cast<double>(reference.size())},
          {"completeness_within_m", completeness_m},
          {"reference_points", reference.size()}};
}

nlohmann::json score_map(const RunTruth& truth, const occupancy::OccupancyMap& map) {
  if (!truth.roadway) return nullptr;
  const sim::World& world = truth.roadway->world;
  const eval::OccupancyScore s =
      eval::score_occupancy(map, [&](const Eigen::Vector3d& p) { return world.distance(p); });
  return {{"free_voxels", s.free_voxels},
          {"occupied_voxels", s.occupied_voxels},
          {"free_in_solid", s.free_in_solid},
          {"free_in_solid_fraction", s.free_in_solid_fraction()},
          {"free_on_surface", s.free_on_surface},
          {"phantom_occupied", s.occupied_in_free_space},
          {"phantom_fraction", s.phantom_fraction()}};
}

}  // namespace minemap::pipeline
