#pragma once
// Procedural coal-mine roadways from a seed: straight and curved pieces, T and
// cross junctions with dead-end branches, a loop variant through two cross-cuts,
// support ribs, pipes, cables, rails, rock piles, equipment and thin obstacles;
// or the feasibility course (course.hpp) with its features at known places.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "minemap/sim/course.hpp"
#include "minemap/sim/world.hpp"

namespace minemap::sim {

enum class SectionKind { kRectangular, kArched, kFromSeed };
enum class LayoutKind { kRoadway, kLoop };

struct RoadwayConfig {
  std::uint64_t seed = 7;
  LayoutKind layout = LayoutKind::kRoadway;
  double length_m = 100.0;  // the main roadway (loop: each of the two parallel ones)
  SectionKind section = SectionKind::kFromSeed;
  double width_m = 4.5;
  double height_m = 3.6;
  double curve_fraction = 0.35;      // share of the length in curves (roadway layout)
  double junction_spacing_m = 45.0;  // mean distance between junctions; 0: none
  double loop_spacing_m = 24.0;      // distance between the loop's parallel roadways
  // The roadways and cross-cuts go on this far past the loop's corners (cross junctions, as
  // around a pillar block) instead of ending in a blank wall where the route turns.
  double loop_stub_m = 6.0;
  double rib_spacing_m = 1.0;  // 0: no ribs
  bool furniture = true;       // pipes, cables, rails, piles, equipment, thin obstacles
  // The feasibility course instead of the random layout: a straight roadway with a
  // thin pipe, a narrow section, a hanging cable and a low roof, then a T junction
  // whose dead-end branch a rock pile blocks while the route turns into the other
  // leg, over a ramp and a step (course.hpp); no rails, no random obstacles. Needs
  // length_m >= 54 (the route's length), width_m >= 3.5 and height_m >= 3.
  bool feasibility_course = false;
  // Throws InputError naming the value at fault.
  void validate() const;
};

// What the generator made, for the metadata file.
struct RoadwaySummary {
  std::string section;
  int cells = 0;
  int curves = 0;
  int t_junctions = 0;
  int cross_junctions = 0;
  int obstacles = 0;
  int thin_obstacles = 0;
  double network_length_m = 0.0;
};

struct Roadway {
  World world;
  std::vector<Eigen::Vector2d> route_xy;  // centre line the rig follows, floor level
  bool closed_route = false;              // the loop returns to its start
  RoadwaySummary summary;
  std::vector<CourseFeature> features;  // the feasibility course's; empty without it
};

[[nodiscard]] Roadway generate_roadway(const RoadwayConfig& config);

}  // namespace minemap::sim
