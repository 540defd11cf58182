#pragma once
// The feasibility course (RoadwayConfig::feasibility_course): known obstacles along a
// short roadway for the tests of the feasible domain, each described for the tests.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "minemap/sim/world.hpp"

namespace minemap::sim {

enum class CourseFeatureKind : std::uint8_t {
  kCrossPipe,      // a 50 mm pipe across the route
  kNarrowSection,  // equipment against both walls leaving a narrow passage
  kHangingCable,   // a 15 mm cable hanging from the roof over the route
  kLowRoof,        // a block hanging from the roof, wall to wall
  kRockPile,       // blocks the dead-end branch of the junction, floor to roof, wall to wall
  kDeadEnd,        // the free pocket behind the rock pile: no path leads there
  kRamp,           // the floor rises, runs flat and descends again
  kStep,           // a slab across the roadway with vertical risers
};

// "cross_pipe", "narrow_section", ... (the metadata's kind).
[[nodiscard]] const char* course_feature_name(CourseFeatureKind kind);

// One feature of the course. Its box (centre, half extents along the roadway (x),
// across it (y) and up (z), rotated by yaw_rad about z) is the solid part inside the
// roadway, except for kNarrowSection (the free passage between its obstacles) and
// kDeadEnd (the free pocket). Fields that do not apply to a kind are 0.
struct CourseFeature {
  CourseFeatureKind kind = CourseFeatureKind::kRamp;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
  double route_s_m = 0.0;  // along the route polyline to the centre (off the route: the junction)
  bool on_route = true;    // the rig drives through (or under) it
  double clear_width_m = 0.0;   // narrow section: width of the passage
  double clearance_m = 0.0;     // low roof, cable, pipe: height of the lowest point above the floor
  double rise_m = 0.0;          // ramp, step: height of the top above the floor
  double slope_length_m = 0.0;  // ramp: horizontal run of each slope
  double top_length_m = 0.0;    // ramp, step: length of the flat top along the roadway
  std::vector<int> obstacles;   // its solids, indices into World::obstacles()
};

namespace detail {

// Where the course lies: the first leg runs along +x from the origin to the junction
// and on as the dead-end branch; the route turns there by 90 degrees into the second leg.
struct CourseLayout {
  double length_m = 55.0;                       // of the route
  double junction_s_m = 30.0;                   // along the first leg
  double dead_end_m = 12.0;                     // the branch past the junction centre
  double turn = 1.0;                            // +1: the route turns left, -1: right
  static constexpr double kMinLength_m = 54.0;  // the step ends 51 m along the route
  [[nodiscard]] Eigen::Vector2d junction_xy() const { return {junction_s_m, 0.0}; }
  [[nodiscard]] Eigen::Vector2d second_axis() const { return {0.0, turn}; }
  [[nodiscard]] std::vector<Eigen::Vector2d> route() const;
};

// Appends the features' obstacles (after those already there) and describes them.
void place_course(const CourseLayout& layout, const CrossSection& section, const RibProfile& ribs,
                  std::uint64_t seed, std::vector<Obstacle>& obstacles,
                  std::vector<CourseFeature>& features);

}  // namespace detail

}  // namespace minemap::sim
