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

using IndexPairs = std::vector<std::pair<std::size_t, std::size_t>>;

// evo's filter_pairs_by_index: delta is a whole number of frames.
IndexPairs pairs_by_index(std::size_t n, std::size_t delta, bool all_pairs) {
  IndexPairs pairs;
  const std::size_t step = all_pairs ? 1 : delta;
  for (std::size_t i = 0; i + delta < n; i += step) pairs.emplace_back(i, i + delta);
  return pairs;
}

// evo's filter_pairs_by_path with all pairs: from each pose, the later pose whose path
// distance from it is nearest to delta (the first on a tie, as numpy.argmin), kept when
// within tolerance_m. distance_from_here is computed as evo does, d[j] - d[i], and is
// non-decreasing in j, so the nearest is one of the two around its lower bound.
IndexPairs all_pairs_by_path(const std::vector<double>& travelled, double delta,
                             double tolerance_m) {
  IndexPairs pairs;
  const std::size_t n = travelled.size();
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const auto gap = [&](std::size_t j) { return (travelled[j] - travelled[i]) - delta; };
    std::size_t lo = i + 1, hi = n;  // first j with gap(j) >= 0, or n
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (gap(mid) >= 0.0) {
        hi = mid;
      } else {
        lo = mid + 1;
      }
    }
    std::size_t best = lo;
    if (lo == n || (lo > i + 1 && std::abs(gap(lo - 1)) <= gap(lo))) {
      best = lo - 1;
      while (best > i + 1 && gap(best - 1) == gap(best)) --best;
    }
    if (std::abs(gap(best)) <= tolerance_m) pairs.emplace_back(i, best);
  }
  return pairs;
}

// evo's filter_pairs_by_path without all pairs: a pose each time the path since the last
// one reaches delta (the first pose is not one), consecutive ones paired.
IndexPairs consecutive_pairs_by_path(const std::vector<Rigid3d>& poses, double delta) {
  std::vector<std::size_t> ids;
  double since_last = 0.0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (i > 0) since_last += (poses[i].translation() - poses[i - 1].translation()).norm();
    if (since_last >= delta) {
      ids.push_back(i);
      since_last = 0.0;
    }
  }
  IndexPairs pairs;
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

IndexPairs rpe_pairs(const std::vector<Rigid3d>& poses, const RpeConfig& config) {
  if (config.delta_unit == DeltaUnit::kFrames) {
    if (!(config.delta >= 1.0)) {
      throw InputError("RPE delta " + std::to_string(config.delta) +
                       " frames: must be at least 1 frame");
    }
    // evo truncates a fractional frame delta (int(delta)).
    const auto delta = static_cast<std::size_t>(config.delta);
    return pairs_by_index(poses.size(), delta, config.all_pairs);
  }
  if (!(config.delta > 0.0)) {
    throw InputError("RPE delta " + std::to_string(config.delta) +
                     " m: must be a positive distance");
  }
  if (!config.all_pairs) return consecutive_pairs_by_path(poses, config.delta);
  std::vector<double> travelled(poses.size(), 0.0);  // evo's accumulated_distances
  for (std::size_t i = 1; i < poses.size(); ++i) {
    travelled[i] = travelled[i - 1] + (poses[i].translation() - poses[i - 1].translation()).norm();
  }
  return all_pairs_by_path(travelled, config.delta, config.delta * config.relative_delta_tolerance);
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
  const auto ids = rpe_pairs(config.pairs_from_reference ? p.reference : p.estimate, config);
  if (ids.empty()) {
    throw InputError("RPE: no pose pairs " + std::to_string(config.delta) +
                     (config.delta_unit == DeltaUnit::kFrames ? " frames" : " m") +
                     " apart on the " + (config.pairs_from_reference ? "reference" : "estimate") +
                     " among " + std::to_string(p.reference.size()) + " matched poses");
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
