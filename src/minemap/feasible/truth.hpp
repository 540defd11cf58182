#pragma once
// Scoring the feasible domain against a known world (a simulated roadway): the world's
// floor and free height sampled in columns finer than the map, the vehicle as a rigid box
// on the least-squares plane of the floor under it, and the figures of the safety claim:
// false feasible (the map says the vehicle fits, the world says its box hits rock or an
// obstacle, or lacks floor) and recall (true feasible poses the map finds).

#include <Eigen/Geometry>
#include <functional>
#include <vector>

#include "minemap/feasible/domain.hpp"

namespace minemap::feasible {

// What is known of the world: its signed distance (positive in free space) and a ray cast
// (distance to the first surface along a unit direction; infinity if none).
struct WorldProbe {
  std::function<double(const Eigen::Vector3d&)> distance;
  std::function<double(const Eigen::Vector3d&, const Eigen::Vector3d&)> cast;
};

struct TruthColumns {
  double resolution_m = 0.025;
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();  // centre of column (0, 0)
  int nx = 0, ny = 0;
  std::vector<float> floor, ceiling;  // NaN floor: no support (rock, inside an obstacle)
  [[nodiscard]] std::size_t index(int ix, int iy) const {
    return static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx) +
           static_cast<std::size_t>(ix);
  }
};

// Casts down from probe_z to the floor and up from it to the first surface, for columns
// resolution_m apart over the box. A probe point inside solid gives no floor.
[[nodiscard]] TruthColumns sample_truth_columns(const WorldProbe& world,
                                                const Eigen::AlignedBox2d& xy, double probe_z,
                                                double resolution_m = 0.025);

// The rigid-box rule: every column under the footprint (length and width plus margin) has
// a floor; the plane through them is no steeper than the vehicle's slope; neighbouring
// columns differ by no more than its step; each column's floor stays below the body
// (plane + ground clearance) and its free height reaches plane + height + margin.
// Why the truth rejects the pose ("step", "body hits overhead", ...); nullptr if it fits.
[[nodiscard]] const char* truth_misfit(const TruthColumns& truth, const io::VehicleConfig& vehicle,
                                       const Pose2& pose);
[[nodiscard]] bool truth_fits(const TruthColumns& truth, const io::VehicleConfig& vehicle,
                              const Pose2& pose);

// A pose the map calls feasible that the truth rejects, and the truth's reason.
struct FalseFeasiblePose {
  Pose2 pose;
  const char* reason = "";
};

struct FeasibleScore {
  static constexpr std::size_t kMaxExamples = 50;  // the first ones in grid order
  std::size_t poses = 0;                           // poses scored (cells x headings)
  std::size_t map_feasible = 0;                    // of those, called feasible by the map
  std::size_t false_feasible = 0;  // ... where the truth says the vehicle does not fit
  std::size_t truth_feasible = 0;  // poses the truth calls feasible, footprint fully observed
  std::size_t recalled = 0;        // ... and the map too
  std::vector<FalseFeasiblePose> false_feasible_examples;  // at most kMaxExamples
  [[nodiscard]] double false_feasible_rate() const {
    return map_feasible == 0
               ? 0.0
               : static_cast<double>(false_feasible) / static_cast<double>(map_feasible);
  }
  [[nodiscard]] double recall() const {
    return truth_feasible == 0
               ? 0.0
               : static_cast<double>(recalled) / static_cast<double>(truth_feasible);
  }
};

// Scores every stride-th cell of the floor grid at every heading bin of the domain.
[[nodiscard]] FeasibleScore score_feasible(const FeasibleDomain& domain, const TruthColumns& truth,
                                           int cell_stride = 4);

// Planned poses whose vehicle box the truth rejects.
[[nodiscard]] std::size_t poses_in_collision(const TruthColumns& truth,
                                             const io::VehicleConfig& vehicle,
                                             const std::vector<PathPose>& path);

}  // namespace minemap::feasible
