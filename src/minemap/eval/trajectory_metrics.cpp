#include "minemap/eval/trajectory_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "minemap/core/error.hpp"

namespace minemap::eval {

namespace {

// Index of the stamp in sorted `stamps` nearest to t (the first on a tie, as numpy.argmin).
std::size_t nearest_index(const std::vector<double>& stamps, double t) {
  const auto it = std::lower_bound(stamps.begin(), stamps.end(), t);
  if (it == stamps.begin()) return 0;
  if (it == stamps.end()) return stamps.size() - 1;
  const std::size_t after = static_cast<std::size_t>(it - stamps.begin());
  return std::abs(stamps[after - 1] - t) <= std::abs(stamps[after] - t) ? after - 1 : after;
}

std::vector<double> stamps_of(const Trajectory& trajectory, double offset) {
  std::vector<double> stamps(trajectory.size());
  for (std::size_t i = 0; i < trajectory.size(); ++i)
    stamps[i] = trajectory[i].timestamp_s + offset;
  return stamps;
}

double pose_error(const Rigid3d& e, PoseRelation relation) {
  constexpr double kPi = 3.14159265358979323846;
  switch (relation) {
    case PoseRelation::kTranslation:
      return e.translation().norm();
    case PoseRelation::kRotationAngleRad:
      return rotation_angle_rad(e);
    case PoseRelation::kRotationAngleDeg:
      return rotation_angle_rad(e) * 180.0 / kPi;
    case PoseRelation::kRotationChordal:
      return (e.rotation_matrix() - Eigen::Matrix3d::Identity()).norm();
    case PoseRelation::kFullTransformation:
      return (e.matrix() - Eigen::Matrix4d::Identity()).norm();
  }
  return 0.0;
}

AssociatedTrajectories aligned_pairs(const Trajectory& reference, const Trajectory& estimate,
                                     const AssociationConfig& association, Alignment alignment,
                                     int n_to_align, Similarity3d& fitted) {
  AssociatedTrajectories pairs = associate(reference, estimate, association);
  fitted = fit_alignment(pairs, alignment, n_to_align);
  for (Rigid3d& pose : pairs.estimate) pose = fitted.apply(pose);
  return pairs;
}

// evo's filter_pairs_by_index / filter_pairs_by_path on the reference poses.
std::vector<std::pair<std::size_t, std::size_t>> rpe_pairs(const std::vector<Rigid3d>& reference,
                                                           const RpeConfig& config) {
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  const std::size_t n = reference.size();
  if (config.delta_unit == DeltaUnit::kFrames) {
    const auto delta = static_cast<std::size_t>(std::llround(config.delta));
    if (delta < 1) throw InputError("RPE delta must be at least 1 frame");
    if (config.all_pairs) {
      for (std::size_t i = 0; i + delta < n; ++i) pairs.emplace_back(i, i + delta);
    } else {
      for (std::size_t i = 0; i + delta < n; i += delta) pairs.emplace_back(i, i + delta);
    }
    return pairs;
  }
  if (!(config.delta > 0.0)) throw InputError("RPE delta must be a positive distance in metres");
  std::vector<double> travelled(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) {
    travelled[i] =
        travelled[i - 1] + (reference[i].translation() - reference[i - 1].translation()).norm();
  }
  if (config.all_pairs) {
    // travelled[] is non-decreasing: the pose nearest to delta further along is
    // one of the two around the lower bound (the first on a tie, as numpy.argmin).
    for (std::size_t i = 0; i + 1 < n; ++i) {
      const double goal = travelled[i] + config.delta;
      const auto first = travelled.begin() + static_cast<long>(i + 1);
      auto it = std::lower_bound(first, travelled.end(), goal);
      if (it == travelled.end() || (it != first && goal - *(it - 1) <= *it - goal)) --it;
      while (it != first && *(it - 1) == *it) --it;
      if (std::abs(*it - goal) <= config.path_tolerance_m) {
        pairs.emplace_back(i, static_cast<std::size_t>(it - travelled.begin()));
      }
    }
    return pairs;
  }
  std::vector<std::size_t> ids;
  double since_last = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) since_last += travelled[i] - travelled[i - 1];
    if (since_last >= config.delta) {
      ids.push_back(i);
      since_last = 0.0;
    }
  }
  for (std::size_t k = 0; k + 1 < ids.size(); ++k) pairs.emplace_back(ids[k], ids[k + 1]);
  return pairs;
}

}  // namespace

AssociatedTrajectories associate(const Trajectory& reference, const Trajectory& estimate,
                                 const AssociationConfig& config) {
  if (reference.empty()) throw InputError("the reference trajectory is empty");
  if (estimate.empty()) throw InputError("the estimated trajectory is empty");
  const bool estimate_longer = estimate.size() > reference.size();
  const std::vector<double> reference_stamps = stamps_of(reference, 0.0);
  const std::vector<double> estimate_stamps = stamps_of(estimate, config.offset_s);
  const std::vector<double>& short_stamps = estimate_longer ? reference_stamps : estimate_stamps;
  const std::vector<double>& long_stamps = estimate_longer ? estimate_stamps : reference_stamps;

  AssociatedTrajectories pairs;
  for (std::size_t s = 0; s < short_stamps.size(); ++s) {
    const std::size_t l = nearest_index(long_stamps, short_stamps[s]);
    if (std::abs(long_stamps[l] - short_stamps[s]) > config.max_difference_s) continue;
    const std::size_t r = estimate_longer ? s : l;
    const std::size_t e = estimate_longer ? l : s;
    pairs.timestamps_s.push_back(reference[r].timestamp_s);
    pairs.reference.push_back(reference[r].world_from_camera);
    pairs.estimate.push_back(estimate[e].world_from_camera);
  }
  if (pairs.reference.empty()) {
    throw InputError("no matching timestamps between the trajectories within " +
                     std::to_string(config.max_difference_s) + " s (offset " +
                     std::to_string(config.offset_s) + " s)");
  }
  return pairs;
}

Similarity3d fit_alignment(const AssociatedTrajectories& pairs, Alignment alignment,
                           int n_to_align) {
  if (alignment == Alignment::kNone) return {};
  std::size_t n = pairs.reference.size();
  if (n_to_align > 0) n = std::min(n, static_cast<std::size_t>(n_to_align));
  std::vector<Eigen::Vector3d> source(n), target(n);
  for (std::size_t i = 0; i < n; ++i) {
    source[i] = pairs.estimate[i].translation();
    target[i] = pairs.reference[i].translation();
  }
  return umeyama_alignment(source, target, alignment == Alignment::kSim3);
}

PoseErrorResult compute_ape(const Trajectory& reference, const Trajectory& estimate,
                            const ApeConfig& config) {
  PoseErrorResult result;
  result.pairs = aligned_pairs(reference, estimate, config.association, config.alignment,
                               config.n_to_align, result.alignment);
  const AssociatedTrajectories& p = result.pairs;
  for (std::size_t i = 0; i < p.reference.size(); ++i) {
    result.errors.push_back(pose_error(p.reference[i].inverse() * p.estimate[i], config.relation));
  }
  result.timestamps_s = p.timestamps_s;
  result.statistics = compute_statistics(result.errors);
  return result;
}

PoseErrorResult compute_rpe(const Trajectory& reference, const Trajectory& estimate,
                            const RpeConfig& config) {
  PoseErrorResult result;
  result.pairs = aligned_pairs(reference, estimate, config.association, config.alignment,
                               config.n_to_align, result.alignment);
  const AssociatedTrajectories& p = result.pairs;
  const auto ids = rpe_pairs(p.reference, config);
  if (ids.empty()) {
    throw InputError("RPE: no pose pairs " + std::to_string(config.delta) +
                     (config.delta_unit == DeltaUnit::kFrames ? " frames" : " m") +
                     " apart among " + std::to_string(p.reference.size()) + " matched poses");
  }
  for (const auto& [i, j] : ids) {
    const Rigid3d reference_motion = p.reference[i].inverse() * p.reference[j];
    const Rigid3d estimate_motion = p.estimate[i].inverse() * p.estimate[j];
    result.errors.push_back(
        pose_error(reference_motion.inverse() * estimate_motion, config.relation));
    result.timestamps_s.push_back(p.timestamps_s[i]);
  }
  result.statistics = compute_statistics(result.errors);
  return result;
}

}  // namespace minemap::eval
