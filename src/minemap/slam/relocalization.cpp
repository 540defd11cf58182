#include "minemap/slam/relocalization.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace minemap::slam {

std::vector<PoseObservation> observations_of(const Frame& frame,
                                             const std::vector<MapPointId>& matches,
                                             const MapStore& map, const RgbdCamera& camera,
                                             std::vector<std::size_t>& features) {
  std::vector<PoseObservation> observations;
  features.clear();
  for (std::size_t i = 0; i < matches.size(); ++i) {
    if (matches[i] == kNoId || !map.has_point(matches[i])) continue;
    const Feature& f = frame.features[i];
    observations.push_back({map.point(matches[i]).position_world, f.pixel, f.u_right, f.has_depth(),
                            camera.level_information[static_cast<std::size_t>(f.octave)],
                            f.stereo_weight});
    features.push_back(i);
  }
  return observations;
}

std::optional<PnpResult> solve_pnp_ransac(const std::vector<Eigen::Vector3d>& points_world,
                                          const std::vector<Eigen::Vector2d>& pixels,
                                          const RgbdCamera& camera,
                                          const RelocalizationConfig& config) {
  if (points_world.size() < 4 || points_world.size() != pixels.size()) return std::nullopt;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (std::size_t i = 0; i < points_world.size(); ++i) {
    object.emplace_back(points_world[i].x(), points_world[i].y(), points_world[i].z());
    image.emplace_back(pixels[i].x(), pixels[i].y());
  }
  const cv::Matx33d k(camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0);
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  const bool ok = cv::solvePnPRansac(
      object, image, k, cv::noArray(), rvec, tvec, false, config.ransac_iterations,
      static_cast<float>(config.ransac_reprojection_px), 0.99, inliers, cv::SOLVEPNP_AP3P);
  if (!ok || static_cast<int>(inliers.size()) < config.min_pnp_inliers) return std::nullopt;
  cv::Mat rotation_cv;
  cv::Rodrigues(rvec, rotation_cv);
  Eigen::Matrix3d rotation;
  cv::cv2eigen(rotation_cv, rotation);
  PnpResult result;
  result.camera_from_world =
      Rigid3d(Eigen::Quaterniond(rotation),
              Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  result.inlier.assign(points_world.size(), false);
  for (int i : inliers) result.inlier[static_cast<std::size_t>(i)] = true;
  result.inliers = static_cast<int>(inliers.size());
  return result;
}

namespace {

std::optional<PoseEstimate> try_candidate(const Frame& frame, const MapStore& map, KeyFrameId kf_id,
                                          std::vector<MapPointId> matches, const RgbdCamera& camera,
                                          const RelocalizationConfig& config,
                                          const PoseOptimizerConfig& pose_config) {
  std::vector<std::size_t> features;
  std::vector<PoseObservation> observations =
      observations_of(frame, matches, map, camera, features);
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> pixels;
  for (const PoseObservation& o : observations) {
    points.push_back(o.point_world);
    pixels.push_back(o.pixel);
  }
  const std::optional<PnpResult> pnp = solve_pnp_ransac(points, pixels, camera, config);
  if (!pnp) return std::nullopt;
  std::vector<MapPointId> kept(frame.size(), kNoId);
  for (std::size_t i = 0; i < features.size(); ++i) {
    if (pnp->inlier[i]) kept[features[i]] = matches[features[i]];
  }
  PoseEstimate estimate;
  estimate.keyframe = kf_id;
  estimate.camera_from_world = pnp->camera_from_world;
  // Two passes: optimize on the PnP inliers, then widen with the keyframe's points.
  for (int pass = 0; pass < 2; ++pass) {
    observations = observations_of(frame, kept, map, camera, features);
    const PoseOptimizationResult optimized =
        optimize_pose(observations, estimate.camera_from_world, camera, pose_config);
    if (optimized.inliers < config.min_pnp_inliers) return std::nullopt;
    estimate.camera_from_world = optimized.camera_from_world;
    for (std::size_t i = 0; i < features.size(); ++i) {
      if (!optimized.inlier[i]) kept[features[i]] = kNoId;
    }
    estimate.inliers = optimized.inliers;
    if (pass == 1) break;
    std::vector<ProjectionQuery> queries;
    const KeyFrame& kf = map.keyframe(kf_id);
    for (std::size_t i = 0; i < kf.points.size(); ++i) {
      const MapPointId p = kf.points[i];
      if (p == kNoId || std::find(kept.begin(), kept.end(), p) != kept.end()) continue;
      const MapPoint& point = map.point(p);
      const int octave = kf.frame.features[i].octave;
      queries.push_back(
          {p, point.position_world, point.descriptor, octave, 1,
           config.search_radius_px * camera.level_scales[static_cast<std::size_t>(octave)],
           std::nullopt});
    }
    search_by_projection(frame, estimate.camera_from_world, camera, queries, {}, kept);
  }
  if (estimate.inliers < config.min_inliers) return std::nullopt;
  estimate.matches = std::move(kept);
  return estimate;
}

}  // namespace

std::vector<RelocalizationCandidate> relocalization_candidates(const Frame& frame,
                                                               const MapStore& map,
                                                               const KeyframeIndex* index,
                                                               const RelocalizationConfig& config) {
  std::vector<RelocalizationCandidate> candidates;
  if (index != nullptr && index->trained()) {
    for (const IndexMatch& m : index->query(frame, config.index_candidates)) {
      if (map.has_keyframe(m.keyframe)) candidates.push_back({m.keyframe, {}, 0});
    }
  } else {
    for (const auto& [id, kf] : map.keyframes()) candidates.push_back({id, {}, 0});
  }
  tbb::parallel_for(std::size_t{0}, candidates.size(), [&](std::size_t i) {
    RelocalizationCandidate& c = candidates[i];
    c.matches = match_by_descriptor(map.keyframe(c.keyframe), frame, {});
    c.count = static_cast<int>(
        std::count_if(c.matches.begin(), c.matches.end(), [](MapPointId p) { return p != kNoId; }));
  });
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const RelocalizationCandidate& a, const RelocalizationCandidate& b) {
                     return a.count > b.count || (a.count == b.count && a.keyframe < b.keyframe);
                   });
  return candidates;
}

std::optional<PoseEstimate> relocalize(const Frame& frame, const MapStore& map,
                                       const RgbdCamera& camera, const RelocalizationConfig& config,
                                       const PoseOptimizerConfig& pose_config,
                                       const KeyframeIndex* index) {
  return relocalize_within(frame, map, camera, config, pose_config, index, std::nullopt).estimate;
}

double PoseBound::distance_m(const Rigid3d& other) const {
  return (other.inverse().translation() - camera_from_world.inverse().translation()).norm();
}

bool PoseBound::contains(const Rigid3d& other) const {
  const double angle_deg = rotation_angle_rad(other * camera_from_world.inverse()) * 180.0 / M_PI;
  return distance_m(other) <= max_distance_m && angle_deg <= max_angle_deg;
}

Relocalization relocalize_within(const Frame& frame, const MapStore& map, const RgbdCamera& camera,
                                 const RelocalizationConfig& config,
                                 const PoseOptimizerConfig& pose_config, const KeyframeIndex* index,
                                 const std::optional<PoseBound>& bound) {
  Relocalization result;
  if (frame.size() == 0 || map.keyframes().empty()) return result;
  std::vector<RelocalizationCandidate> candidates =
      relocalization_candidates(frame, map, index, config);
  for (std::size_t rank = 0; rank < candidates.size() && rank < config.max_candidates; ++rank) {
    RelocalizationCandidate& c = candidates[rank];
    if (c.count < config.min_candidate_matches) break;
    std::optional<PoseEstimate> estimate =
        try_candidate(frame, map, c.keyframe, std::move(c.matches), camera, config, pose_config);
    if (!estimate) continue;
    if (bound && !bound->contains(estimate->camera_from_world)) {
      if (result.refused++ == 0) result.first_refused = std::move(estimate);
      continue;
    }
    result.estimate = std::move(estimate);
    return result;
  }
  return result;
}

}  // namespace minemap::slam
