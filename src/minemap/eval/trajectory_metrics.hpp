#pragma once
// Absolute and relative pose error with the definitions of the evo tool
// (github.com/MichaelGrupp/evo): association by nearest timestamp, Umeyama
// alignment of the estimate onto the reference, APE_i = inv(Q_i) P_i and
// RPE_ij = inv(inv(Q_i) Q_j) inv(P_i) P_j.

#include <utility>
#include <vector>

#include "minemap/eval/statistics.hpp"
#include "minemap/geometry/rigid3.hpp"
#include "minemap/geometry/umeyama.hpp"

namespace minemap::eval {

struct AssociationConfig {
  double max_difference_s = 0.01;  // evo's --t_max_diff default
  double offset_s = 0.0;           // added to the estimate's stamps (evo's --t_offset)
};

// Pose pairs matched in time; reference[i] and estimate[i] belong together.
struct AssociatedTrajectories {
  std::vector<double> timestamps_s;  // the reference's stamps
  std::vector<Rigid3d> reference;
  std::vector<Rigid3d> estimate;
};

// evo's rule: every pose of the shorter trajectory is matched to the nearest
// stamp of the longer one, kept when closer than max_difference_s.
[[nodiscard]] AssociatedTrajectories associate(const Trajectory& reference,
                                               const Trajectory& estimate,
                                               const AssociationConfig& config);

enum class Alignment { kNone, kSe3, kSim3 };

// The similarity that maps the estimate onto the reference, fitted on positions
// of the first n_to_align pairs (all when <= 0). Identity for kNone.
[[nodiscard]] Similarity3d fit_alignment(const AssociatedTrajectories& pairs, Alignment alignment,
                                         int n_to_align = -1);

enum class PoseRelation {
  kTranslation,         // |t(E)| in metres (evo's trans_part, the default)
  kRotationAngleDeg,    // rotation angle of E in degrees
  kRotationAngleRad,    // rotation angle of E in radians
  kRotationChordal,     // |R(E) - I|_F (evo's rot_part)
  kFullTransformation,  // |E - I|_F (evo's full)
};

struct ApeConfig {
  AssociationConfig association;
  Alignment alignment = Alignment::kNone;
  int n_to_align = -1;
  PoseRelation relation = PoseRelation::kTranslation;
};

enum class DeltaUnit { kFrames, kMeters };

struct RpeConfig {
  AssociationConfig association;
  Alignment alignment = Alignment::kNone;
  int n_to_align = -1;
  PoseRelation relation = PoseRelation::kTranslation;
  double delta = 1.0;  // frames: truncated to a whole number, as evo's int(delta)
  DeltaUnit delta_unit = DeltaUnit::kFrames;
  bool all_pairs = false;  // evo's --all_pairs: overlapping pairs from every pose
  // With all_pairs and metres, a pair is kept when its path length is within
  // delta * relative_delta_tolerance of delta (evo's --delta_tol, default 0.1).
  double relative_delta_tolerance = 0.1;
  // Pairs are chosen on the (aligned) estimate's path, as evo's default
  // pairs_from_reference=False; true chooses them on the reference's.
  bool pairs_from_reference = false;
};

// The index pairs (i, j) of the RPE among `poses`, with evo's id_pairs_from_delta rule
// (filter_pairs_by_index, filter_pairs_by_path). Throws InputError on a delta below 1 frame
// or not positive in metres.
[[nodiscard]] std::vector<std::pair<std::size_t, std::size_t>> rpe_pairs(
    const std::vector<Rigid3d>& poses, const RpeConfig& config);

struct PoseErrorResult {
  ErrorStatistics statistics;
  std::vector<double> errors;
  std::vector<double> timestamps_s;  // of each error (RPE: the pair's first pose)
  Similarity3d alignment;            // estimate -> reference
  AssociatedTrajectories pairs;      // with the estimate already aligned
};

[[nodiscard]] PoseErrorResult compute_ape(const Trajectory& reference, const Trajectory& estimate,
                                          const ApeConfig& config);
[[nodiscard]] PoseErrorResult compute_rpe(const Trajectory& reference, const Trajectory& estimate,
                                          const RpeConfig& config);

}  // namespace minemap::eval
