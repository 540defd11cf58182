#include "minemap/sim/roadway.hpp"

#include <array>
#include <cmath>
#include <numbers>
#include <sstream>

#include "minemap/core/error.hpp"
#include "minemap/sim/cell_geometry.hpp"
#include "minemap/sim/random.hpp"

namespace minemap::sim {

namespace {

constexpr double kJointOverlap_m = 0.05;  // cells overlap at joints so their union is seamless
constexpr double kRibClearance_m = 0.3;

// A portable stream of uniforms (std distributions differ between libraries).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : seed_(seed) {}
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(mix64(seed_ ^ mix64(++counter_)) >> 11) * 0x1p-53;
  }
  bool chance(double p) { return uniform(0.0, 1.0) < p; }

 private:
  std::uint64_t seed_;
  std::uint64_t counter_ = 0;
};

struct Segment {
  bool curve = false;     // one rib at its middle
  bool junction = false;  // no ribs, no furniture
};

// A polyline of roadway with its joints, dead ends or overlapping open ends.
struct Leg {
  std::vector<Eigen::Vector2d> vertices;
  std::vector<Segment> segments;
  double start_extension_m = 0.0;  // > 0: open end reaching past the first vertex
  double end_extension_m = 0.0;
  double start_clearance_m = kRibClearance_m;  // no ribs this close to the ends
  double end_clearance_m = kRibClearance_m;
};

Eigen::Vector2d direction(double heading) { return {std::cos(heading), std::sin(heading)}; }

void set_ribs(Cell& cell, const Segment& segment, double length, double clear_start,
              double clear_end, double spacing, double thickness) {
  if (spacing <= 0.0 || segment.junction) return;
  if (segment.curve) {
    if (length < thickness + 2.0 * kJointOverlap_m + 0.2) return;
    cell.rib_spacing_m = spacing;
    cell.rib_first_m = cell.rib_last_m = 0.5 * length;
    return;
  }
  const double usable = length - clear_start - clear_end;
  if (usable < 0.0) return;
  const double n = std::floor(usable / spacing);
  cell.rib_spacing_m = spacing;
  cell.rib_first_m = clear_start + 0.5 * (usable - n * spacing);
  cell.rib_last_m = cell.rib_first_m + n * spacing;
}

void append_cells(const Leg& leg, const CrossSection& section, double rib_spacing,
                  const RibProfile& ribs, std::vector<Cell>& cells) {
  const std::size_t n = leg.segments.size();
  std::vector<Eigen::Vector2d> axes;
  for (std::size_t i = 0; i < n; ++i) {
    axes.push_back((leg.vertices[i + 1] - leg.vertices[i]).normalized());
  }
  for (std::size_t i = 0; i < n; ++i) {
    Cell cell;
    cell.section = section;
    cell.origin_xy = leg.vertices[i];
    cell.axis_xy = axes[i];
    const double length = (leg.vertices[i + 1] - leg.vertices[i]).norm();
    if (i == 0) {
      cell.start_normal_xy = axes[i];
      cell.start_point_xy = leg.vertices[i] - leg.start_extension_m * axes[i];
    } else {
      cell.start_normal_xy = (axes[i - 1] + axes[i]).normalized();
      cell.start_point_xy = leg.vertices[i] - kJointOverlap_m * cell.start_normal_xy;
    }
    if (i + 1 == n) {
      cell.end_normal_xy = -axes[i];
      cell.end_point_xy = leg.vertices[i + 1] + leg.end_extension_m * axes[i];
    } else {
      const Eigen::Vector2d bisector = (axes[i] + axes[i + 1]).normalized();
      cell.end_normal_xy = -bisector;
      cell.end_point_xy = leg.vertices[i + 1] + kJointOverlap_m * bisector;
    }
    const double clear_start = i == 0 ? leg.start_clearance_m : kRibClearance_m;
    const double clear_end = i + 1 == n ? leg.end_clearance_m : kRibClearance_m;
    set_ribs(cell, leg.segments[i], length, clear_start, clear_end, rib_spacing, ribs.thickness_m);
    const int index = static_cast<int>(cells.size());
    if (i > 0) cell.start_neighbour = index - 1;
    if (i + 1 < n) cell.end_neighbour = index + 1;
    cells.push_back(cell);
  }
}

struct Junction {
  Eigen::Vector2d center;
  Eigen::Vector2d axis;  // of the main roadway
  int sides = 0;         // bit 1: left branch, bit 2: right branch
};

// The main roadway: alternating straight pieces and curves, junctions on the straights.
Leg main_leg(const RoadwayConfig& config, double half_width, Rng& rng, RoadwaySummary& summary,
             std::vector<Junction>& junctions) {
  Leg leg;
  leg.vertices.push_back(Eigen::Vector2d::Zero());
  double heading = 0.0, s = 0.0;
  const double chunk = config.rib_spacing_m > 0.0 ? config.rib_spacing_m : 1.0;
  double next_junction = config.junction_spacing_m * rng.uniform(0.5, 1.0);
  bool last_was_curve = true;  // start straight
  while (s < config.length_m - 1e-6) {
    const double remaining = config.length_m - s;
    if (!last_was_curve && remaining > 12.0 && rng.chance(config.curve_fraction * 1.5)) {
      const double sign =
          std::abs(heading) > 0.45 ? -std::copysign(1.0, heading) : (rng.chance(0.5) ? 1.0 : -1.0);
      const double radius = rng.uniform(15.0, 40.0);
      const double angle =
          std::min(rng.uniform(20.0, 60.0) * std::numbers::pi / 180.0, (remaining - 4.0) / radius);
      const int chunks = std::max(1, static_cast<int>(std::round(radius * angle / chunk)));
      const double step = angle / chunks;
      for (int k = 0; k < chunks; ++k) {
        const double chord = 2.0 * radius * std::sin(0.5 * step);
        heading += sign * step;
        leg.vertices.push_back(leg.vertices.back() +
                               chord * direction(heading - 0.5 * sign * step));
        leg.segments.push_back({true, false});
        s += chord;
      }
      ++summary.curves;
      last_was_curve = true;
      continue;
    }
    double length = std::min(remaining, rng.uniform(15.0, 40.0));
    if (remaining - length < 8.0) length = remaining;
    const Eigen::Vector2d axis = direction(heading), start = leg.vertices.back();
    double x = 0.0;
    // Junction zones split the straight piece.
    while (config.junction_spacing_m > 0.0) {
      const double xj = std::max(next_junction - s, x + 8.0), zone = half_width + 0.4;
      if (xj > length - 8.0) break;
      leg.vertices.push_back(start + (xj - zone) * axis);
      leg.segments.push_back({false, false});
      leg.vertices.push_back(start + (xj + zone) * axis);
      leg.segments.push_back({false, true});
      const double kind = rng.uniform(0.0, 3.0);
      const int sides = kind < 1.0 ? 1 : kind < 2.0 ? 2 : 3;
      junctions.push_back({start + xj * axis, axis, sides});
      (sides == 3 ? summary.cross_junctions : summary.t_junctions)++;
      x = xj + zone;
      next_junction = s + xj + config.junction_spacing_m * rng.uniform(0.7, 1.3);
    }
    leg.vertices.push_back(start + length * axis);
    leg.segments.push_back({false, false});
    s += length;
    last_was_curve = false;
  }
  return leg;
}

Leg straight_leg(const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
  Leg leg;
  leg.vertices = {from, to};
  leg.segments = {Segment{}};
  return leg;
}

// The feasibility course's legs: along +x through the junction to the dead end, and
// from the junction centre along the route's second direction.
std::vector<Leg> course_legs(const detail::CourseLayout& course, double half_width) {
  const double zone = half_width + 0.4, xj = course.junction_s_m;
  Leg first;
  first.vertices = {Eigen::Vector2d::Zero(), Eigen::Vector2d(xj - zone, 0.0),
                    Eigen::Vector2d(xj + zone, 0.0), Eigen::Vector2d(xj + course.dead_end_m, 0.0)};
  first.segments = {Segment{}, Segment{false, true}, Segment{}};
  Leg second;
  const Eigen::Vector2d j = course.junction_xy(), axis = course.second_axis();
  second.vertices = {j, j + zone * axis, j + (course.length_m - xj) * axis};
  second.segments = {Segment{false, true}, Segment{}};
  return {first, second};
}

// Places pipes, cables and rails along a leg, and obstacles at slots along it.
class Furnisher {
 public:
  struct Options {
    bool rails = true;
    bool obstacle_slots = true;  // rock piles, equipment, thin obstacles
  };
  Furnisher(const CrossSection& section, const RibProfile& ribs, Rng& rng, Options options)
      : section_(section),
        shape_(detail::section_shape(section)),
        ribs_(ribs),
        rng_(rng),
        options_(options) {}

  void furnish(const Leg& leg, std::vector<Obstacle>& obstacles, std::vector<Lamp>& lamps,
               RoadwaySummary& summary) {
    double total = 0.0;
    for (std::size_t i = 0; i + 1 < leg.vertices.size(); ++i) {
      total += (leg.vertices[i + 1] - leg.vertices[i]).norm();
    }
    double s = 0.0, next_slot = rng_.uniform(8.0, 14.0), next_lamp = 6.0;
    for (std::size_t i = 0; i < leg.segments.size(); ++i) {
      const Eigen::Vector2d origin = leg.vertices[i];
      const Eigen::Vector2d axis = (leg.vertices[i + 1] - origin).normalized();
      const double length = (leg.vertices[i + 1] - origin).norm();
      const Frame frame{origin, axis, detail::perpendicular(axis)};
      linear_furniture(frame, length, leg.segments[i], obstacles);
      for (; next_lamp < s + length; next_lamp += 12.0) {
        lamps.push_back({frame.at(next_lamp - s, 0.0, section_.height_m - 0.2)});
      }
      for (; next_slot < s + length; next_slot += rng_.uniform(10.0, 16.0)) {
        const double x = next_slot - s;
        const bool usable = !leg.segments[i].curve && !leg.segments[i].junction && x > 3.0 &&
                            x < length - 3.0 && next_slot > 6.0 && next_slot < total - 6.0;
        if (usable && options_.obstacle_slots && rng_.chance(0.8)) {
          place_obstacle(frame, x, obstacles, summary);
        }
      }
      s += length;
    }
  }

 private:
  struct Frame {
    Eigen::Vector2d origin, axis, perp;
    [[nodiscard]] Eigen::Vector3d at(double x, double y, double z) const {
      const Eigen::Vector2d p = origin + x * axis + y * perp;
      return {p.x(), p.y(), z};
    }
    [[nodiscard]] double yaw() const { return std::atan2(axis.y(), axis.x()); }
  };

  [[nodiscard]] double roof_z(double y) const {
    if (!shape_.arched) return shape_.height;
    return shape_.arch_center_z + std::sqrt(shape_.arch_radius * shape_.arch_radius - y * y);
  }

  // Pipe and cable on the walls, two rails on the floor, in pieces of <= 4 m.
  void linear_furniture(const Frame& f, double length, const Segment& segment,
                        std::vector<Obstacle>& out) const {
    const double hw = shape_.half_width;
    const int pieces = std::max(1, static_cast<int>(std::ceil(length / 4.0)));
    for (int k = 0; k < pieces; ++k) {
      const double x0 = length * k / pieces, x1 = length * (k + 1) / pieces;
      if (!segment.junction) {
        const double pipe_y = hw - ribs_.depth_m - 0.14,
                     pipe_z = std::min(2.1, roof_z(pipe_y) - 0.5);
        out.push_back({Obstacle::Shape::kCapsule, Material::kPipe, f.at(x0, pipe_y, pipe_z),
                       f.at(x1, pipe_y, pipe_z), 0.1, 0.0});
        const double cable_y = -(hw - ribs_.depth_m - 0.05);
        out.push_back({Obstacle::Shape::kCapsule, Material::kCable, f.at(x0, cable_y, 1.7),
                       f.at(x1, cable_y, 1.7), 0.03, 0.0});
      }
      for (const double y : {-0.5, 0.5}) {
        if (!options_.rails) break;
        out.push_back({Obstacle::Shape::kBox, Material::kSteel, f.at(0.5 * (x0 + x1), y, 0.07),
                       Eigen::Vector3d(0.5 * (x1 - x0), 0.035, 0.07), 0.0, f.yaw()});
      }
    }
  }

  void place_obstacle(const Frame& f, double x, std::vector<Obstacle>& out,
                      RoadwaySummary& summary) {
    const double hw = shape_.half_width, side = rng_.chance(0.5) ? 1.0 : -1.0;
    const double wall = hw - ribs_.depth_m - 0.1;
    const double kind = rng_.uniform(0.0, 4.0);
    if (kind < 1.0) {  // a rock pile against the wall
      for (int k = 0; k < 4; ++k) {
        const double r = rng_.uniform(0.35, 0.7);
        out.push_back({Obstacle::Shape::kSphere, Material::kRockPile,
                       f.at(x + rng_.uniform(-0.8, 0.8),
                            side * (wall - 0.5 + rng_.uniform(-0.15, 0.1)), -0.3 * r),
                       Eigen::Vector3d::Zero(), r, 0.0});
      }
    } else if (kind < 2.0) {  // equipment: shuttle-car box, transformer or parked vehicle
      const std::array<Eigen::Vector3d, 3> sizes = {Eigen::Vector3d(3.0, 1.3, 1.4),
                                                    Eigen::Vector3d(1.4, 1.1, 1.5),
                                                    Eigen::Vector3d(2.6, 1.4, 1.7)};
      Eigen::Vector3d half = 0.5 * sizes[static_cast<std::size_t>(rng_.uniform(0.0, 2.999))];
      half.y() = std::min(half.y(), wall - 0.75);
      out.push_back({Obstacle::Shape::kBox, Material::kEquipment,
                     f.at(x, side * (wall - half.y()), half.z()), half, 0.0, f.yaw()});
    } else if (kind < 3.0) {  // a cable hanging from the roof
      const double y = side * 1.1;
      out.push_back({Obstacle::Shape::kCapsule, Material::kCable, f.at(x, y, roof_z(y) - 0.03),
                     f.at(x, y, 1.0), 0.015, 0.0});
      ++summary.thin_obstacles;
    } else {  // a pipe across the roadway above the vehicle
      const double z = std::min(section_.wall_height_m, section_.height_m - 0.3) - 0.25;
      out.push_back({Obstacle::Shape::kCapsule, Material::kPipe, f.at(x, -hw - 0.1, z),
                     f.at(x, hw + 0.1, z), 0.05, 0.0});
      ++summary.thin_obstacles;
    }
  }

  CrossSection section_;
  detail::SectionShape shape_;
  RibProfile ribs_;
  Rng& rng_;
  Options options_;
};

CrossSection make_section(const RoadwayConfig& config, Rng& rng) {
  CrossSection section{config.width_m, config.height_m, config.height_m};
  const bool arched = config.section == SectionKind::kArched ||
                      (config.section == SectionKind::kFromSeed && rng.chance(0.5));
  if (arched) section.wall_height_m = config.height_m - 0.33 * config.height_m;
  return section;
}

// Out along one roadway, back through a parallel one, joined by two cross-cuts.
std::vector<Leg> loop_legs(const RoadwayConfig& config, double half_width) {
  const double l = config.length_m, d = config.loop_spacing_m;
  const std::array<Eigen::Vector2d, 4> corners = {Eigen::Vector2d(0, 0), Eigen::Vector2d(l, 0),
                                                  Eigen::Vector2d(l, d), Eigen::Vector2d(0, d)};
  std::vector<Leg> legs;
  for (std::size_t i = 0; i < 4; ++i) {
    const Eigen::Vector2d from = corners[i], to = corners[(i + 1) % 4];
    Leg leg;
    const int pieces = std::max(1, static_cast<int>(std::round((to - from).norm() / 20.0)));
    for (int k = 0; k <= pieces; ++k) leg.vertices.push_back(from + (to - from) * k / pieces);
    leg.segments.assign(static_cast<std::size_t>(pieces), Segment{});
    // Every leg runs on past the corners: cross junctions.
    leg.start_extension_m = leg.end_extension_m = half_width + config.loop_stub_m;
    leg.start_clearance_m = leg.end_clearance_m = half_width + kRibClearance_m;
    legs.push_back(std::move(leg));
  }
  return legs;
}

double leg_length(const Leg& leg) {
  double total = 0.0;
  for (std::size_t i = 0; i + 1 < leg.vertices.size(); ++i) {
    total += (leg.vertices[i + 1] - leg.vertices[i]).norm();
  }
  return total;
}

// The main roadway, then the dead-end branches of its junctions.
std::vector<Leg> random_legs(const RoadwayConfig& config, double half_width, Rng& rng,
                             RoadwaySummary& summary) {
  std::vector<Junction> junctions;
  std::vector<Leg> legs = {main_leg(config, half_width, rng, summary, junctions)};
  for (const Junction& j : junctions) {
    const Eigen::Vector2d perp = detail::perpendicular(j.axis);
    for (const int side : {1, 2}) {
      if (!(j.sides & side)) continue;
      Leg branch = straight_leg(
          j.center, j.center + (side == 1 ? 1.0 : -1.0) * rng.uniform(8.0, 14.0) * perp);
      branch.start_clearance_m = half_width + kRibClearance_m;
      legs.push_back(std::move(branch));
    }
  }
  return legs;
}

}  // namespace

Roadway generate_roadway(const RoadwayConfig& config) {
  config.validate();
  Rng rng(mix64(config.seed ^ 0x5eedULL));
  const RibProfile ribs;
  const CrossSection section = make_section(config, rng);
  const double half_width = 0.5 * section.width_m;
  Roadway roadway;
  roadway.summary.section = section.arched() ? "arched" : "rectangular";
  std::vector<Leg> legs, furnished;
  detail::CourseLayout course;
  if (config.layout == LayoutKind::kLoop) {
    legs = loop_legs(config, half_width);
    furnished = {legs[0], legs[2]};
    roadway.route_xy = {legs[0].vertices.front(), legs[1].vertices.front(),
                        legs[2].vertices.front(), legs[3].vertices.front(),
                        legs[0].vertices.front()};
    roadway.closed_route = true;
  } else if (config.feasibility_course) {
    course.length_m = config.length_m;
    course.turn = rng.chance(0.5) ? 1.0 : -1.0;
    legs = course_legs(course, half_width);
    furnished = legs;
    roadway.route_xy = course.route();
    ++roadway.summary.t_junctions;
  } else {
    legs = random_legs(config, half_width, rng, roadway.summary);
    furnished = {legs[0]};
    roadway.route_xy = legs[0].vertices;
  }
  std::vector<Cell> cells;
  for (const Leg& leg : legs) {
    append_cells(leg, section, config.rib_spacing_m, ribs, cells);
    roadway.summary.network_length_m += leg_length(leg);
  }
  std::vector<Obstacle> obstacles;
  std::vector<Lamp> lamps;
  Furnisher::Options furnish_options;
  furnish_options.rails = furnish_options.obstacle_slots = !config.feasibility_course;
  Furnisher furnisher(section, ribs, rng, furnish_options);
  for (const Leg& leg : furnished) {
    if (config.furniture) {
      furnisher.furnish(leg, obstacles, lamps, roadway.summary);
    } else {
      std::vector<Obstacle> ignored;
      RoadwaySummary unused;
      furnisher.furnish(leg, ignored, lamps, unused);
    }
  }
  if (config.feasibility_course) {
    detail::place_course(course, section, ribs, config.seed, obstacles, roadway.features);
    for (const CourseFeature& f : roadway.features) {
      const bool thin =
          f.kind == CourseFeatureKind::kCrossPipe || f.kind == CourseFeatureKind::kHangingCable;
      if (thin) ++roadway.summary.thin_obstacles;
    }
  }
  roadway.summary.cells = static_cast<int>(cells.size());
  roadway.summary.obstacles = static_cast<int>(obstacles.size());
  roadway.world = World(std::move(cells), std::move(obstacles), std::move(lamps), ribs);
  return roadway;
}

namespace {
std::string num(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}
}  // namespace

void RoadwayConfig::validate() const {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw InputError("sim: " + what);
  };
  require(std::isfinite(length_m) && length_m >= 10.0 && length_m <= 20000.0,
          "length " + num(length_m) + " m outside [10, 20000]");
  require(width_m >= 3.0 && width_m <= 8.0, "width " + num(width_m) + " m outside [3, 8]");
  require(height_m >= 2.5 && height_m <= 6.0, "height " + num(height_m) + " m outside [2.5, 6]");
  require(curve_fraction >= 0.0 && curve_fraction <= 1.0,
          "curve fraction " + num(curve_fraction) + " outside [0, 1]");
  require(junction_spacing_m == 0.0 || junction_spacing_m >= 15.0,
          "junction spacing " + num(junction_spacing_m) + " m: 0 or at least 15");
  require(loop_spacing_m >= width_m + 5.0,
          "loop spacing " + num(loop_spacing_m) + " m below width + 5 m");
  require(loop_stub_m >= 0.0 && loop_stub_m <= 50.0,
          "loop stub " + num(loop_stub_m) + " m outside [0, 50]");
  require(rib_spacing_m == 0.0 || (rib_spacing_m >= 0.5 && rib_spacing_m <= 5.0),
          "rib spacing " + num(rib_spacing_m) + " m: 0 or within [0.5, 5]");
  if (!feasibility_course) return;
  require(layout == LayoutKind::kRoadway, "the feasibility course needs the roadway layout");
  require(length_m >= detail::CourseLayout::kMinLength_m,
          "length " + num(length_m) + " m below the feasibility course's " +
              num(detail::CourseLayout::kMinLength_m));
  require(width_m >= 3.5, "width " + num(width_m) + " m below the feasibility course's 3.5");
  require(height_m >= 3.0, "height " + num(height_m) + " m below the feasibility course's 3");
}

}  // namespace minemap::sim
