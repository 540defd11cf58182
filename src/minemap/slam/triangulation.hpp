#pragma once
// New map points from two views: the keypoints of a new keyframe that have no map point yet
// are matched by descriptor to the free keypoints of a covisible keyframe (epipolar
// constraint, rotation consistency) and triangulated linearly; a point is kept only in front
// of both cameras, with small reprojection errors in both, a distance ratio consistent with
// the two octaves, and enough parallax (else it comes from the better depth reading).

#include <Eigen/Core>
#include <optional>
#include <utility>
#include <vector>

#include "minemap/geometry/rigid3.hpp"
#include "minemap/slam/frame.hpp"
#include "minemap/slam/map_store.hpp"

namespace minemap::slam {

struct TriangulationConfig {
  std::size_t neighbours = 10;          // best covisible keyframes of the new one (ORB-SLAM, RGB-D)
  int max_distance = 50;                // ORB-SLAM's TH_LOW
  double ratio = 0.6;                   // best / second best along the epipolar band
  double epipolar_chi2 = 3.84;          // 95 % for 1 degree of freedom, times the octave's sigma^2
  double max_parallax_cosine = 0.9998;  // rays closer than ~1.1 degree give no depth
  double chi2_mono = 5.991;
  double chi2_stereo = 7.815;
  double scale_consistency = 1.5;  // times the pyramid's scale factor
  double min_baseline_m = 0.08;    // closer keyframe pairs are skipped (ORB-SLAM: the baseline)
};

// A putative correspondence between feature `first` of one keyframe and `second` of another.
using FeaturePair = std::pair<int, int>;

// Free features (no map point) of `a` matched to free features of `b` by descriptor,
// mutual best within the epipolar band, ratio test and rotation histogram.
[[nodiscard]] std::vector<FeaturePair> match_for_triangulation(const KeyFrame& a, const KeyFrame& b,
                                                               const RgbdCamera& camera,
                                                               const TriangulationConfig& config);

// Linear (DLT) triangulation of two normalized image rays (x/z, y/z, 1) seen from two
// cameras; nullopt when the system is degenerate.
[[nodiscard]] std::optional<Eigen::Vector3d> triangulate_linear(const Rigid3d& a_from_world,
                                                                const Eigen::Vector3d& ray_a,
                                                                const Rigid3d& b_from_world,
                                                                const Eigen::Vector3d& ray_b);

// The world position a match supports, after the checks of the file comment; nullopt when
// any fails.
[[nodiscard]] std::optional<Eigen::Vector3d> triangulate_match(const KeyFrame& a, const KeyFrame& b,
                                                               const FeaturePair& match,
                                                               const RgbdCamera& camera,
                                                               const TriangulationConfig& config);

// Runs the above against the keyframe's best covisible neighbours and adds the points to the
// store (observed by both keyframes). Returns the new points' ids.
std::vector<MapPointId> triangulate_new_points(MapStore& map, KeyFrameId keyframe,
                                               const RgbdCamera& camera,
                                               const TriangulationConfig& config);

}  // namespace minemap::slam
