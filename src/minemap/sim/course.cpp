#include "minemap/sim/course.hpp"

#include <array>
#include <cmath>

#include "minemap/sim/cell_geometry.hpp"
#include "minemap/sim/random.hpp"

namespace minemap::sim {

const char* course_feature_name(CourseFeatureKind kind) {
  switch (kind) {
    case CourseFeatureKind::kCrossPipe:
      return "cross_pipe";
    case CourseFeatureKind::kNarrowSection:
      return "narrow_section";
    case CourseFeatureKind::kHangingCable:
      return "hanging_cable";
    case CourseFeatureKind::kLowRoof:
      return "low_roof";
    case CourseFeatureKind::kRockPile:
      return "rock_pile";
    case CourseFeatureKind::kDeadEnd:
      return "dead_end";
    case CourseFeatureKind::kRamp:
      return "ramp";
    case CourseFeatureKind::kStep:
      return "step";
  }
  return "unknown";
}

namespace detail {

std::vector<Eigen::Vector2d> CourseLayout::route() const {
  return {Eigen::Vector2d::Zero(), junction_xy(),
          junction_xy() + (length_m - junction_s_m) * second_axis()};
}

namespace {

// The design of the course, metres along a leg from its start (x), across (y), up (z).
// Thin obstacles over the route, above the rig's camera (1.5-1.6 m) but below a 2.3 m
// roof bolter:
constexpr double kPipeX = 6.0, kPipeBottom = 2.2, kPipeRadius = 0.05;
constexpr double kCableX = 16.5, kCableBottom = 2.0, kCableRadius = 0.015;
// 2.2 m wide: a 1.2 m inspection vehicle fits, a 3.0-3.3 m shuttle car does not.
constexpr double kNarrowX = 11.5, kNarrowHalfLength = 2.0, kNarrowHalfWidth = 1.1;
constexpr double kNarrowLeftHeight = 1.8, kNarrowRightHeight = 1.5;
// 1.9 m headroom: a 1.5 m vehicle passes under, a 2.3 m roof bolter does not.
constexpr double kLowRoofX = 21.5, kLowRoofHalfLength = 1.5, kLowRoofBottom = 1.9;
// Far enough into the branch that its boulders stay out of the main roadway.
constexpr double kPileGap = 2.0;  // from the branch's mouth (the main roadway's wall) to the pile
constexpr double kPileHalfThickness = 0.6;
// On the second leg, from the junction centre. A 10 % grade (5.7 degrees) that vehicles
// climb; a 0.25 m step, above the usual 0.15-0.2 m a vehicle may climb.
constexpr double kRampX = 11.0, kRampRise = 0.4, kRampGrade = 0.1, kRampTop = 2.0;
constexpr double kStepX = 20.0, kStepRise = 0.25, kStepLength = 2.0;
constexpr double kIntoRock = 0.2;  // solids reach this far into walls, roof and floor

struct Frame {
  Eigen::Vector2d origin, axis, perp;
  double route_s = 0.0;  // at the origin
  [[nodiscard]] Eigen::Vector3d at(double x, double y, double z) const {
    const Eigen::Vector2d p = origin + x * axis + y * perp;
    return {p.x(), p.y(), z};
  }
  [[nodiscard]] double yaw() const { return std::atan2(axis.y(), axis.x()); }
};

class Placer {
 public:
  Placer(const CrossSection& section, const RibProfile& ribs, std::uint64_t seed,
         std::vector<Obstacle>& obstacles, std::vector<CourseFeature>& features)
      : hw_(0.5 * section.width_m),
        height_(section.height_m),
        ribs_(ribs),
        seed_(seed),
        obstacles_(obstacles),
        features_(features) {}

  void first_leg(const Frame& f, const CourseLayout& layout) {
    cross_pipe(f);
    narrow_section(f);
    hanging_cable(f);
    low_roof(f);
    rock_pile(f, layout);
  }

  void second_leg(const Frame& f) {
    ramp(f);
    step(f);
  }

 private:
  // A feature whose box is centred at (x, y, z) in the frame.
  CourseFeature& describe(CourseFeatureKind kind, const Frame& f, Eigen::Vector3d local,
                          const Eigen::Vector3d& half) {
    CourseFeature feature;
    feature.kind = kind;
    feature.center = f.at(local.x(), local.y(), local.z());
    feature.half_extents = half;
    feature.yaw_rad = f.yaw();
    feature.route_s_m = f.route_s + local.x();
    features_.push_back(feature);
    return features_.back();
  }
  int add(const Obstacle& o) {
    obstacles_.push_back(o);
    return static_cast<int>(obstacles_.size()) - 1;
  }
  Obstacle box(const Frame& f, double x, double y0, double y1, double z0, double z1,
               double half_length, Material material) const {
    return {Obstacle::Shape::kBox,
            material,
            f.at(x, 0.5 * (y0 + y1), 0.5 * (z0 + z1)),
            Eigen::Vector3d(half_length, 0.5 * (y1 - y0), 0.5 * (z1 - z0)),
            0.0,
            f.yaw()};
  }

  void cross_pipe(const Frame& f) {
    const double z = kPipeBottom + kPipeRadius;
    CourseFeature& d = describe(CourseFeatureKind::kCrossPipe, f, {kPipeX, 0.0, z},
                                {kPipeRadius, hw_, kPipeRadius});
    d.clearance_m = kPipeBottom;
    d.obstacles.push_back(
        add({Obstacle::Shape::kCapsule, Material::kPipe, f.at(kPipeX, -hw_ - 0.1, z),
             f.at(kPipeX, hw_ + 0.1, z), kPipeRadius, 0.0}));
  }

  // Equipment against the left wall, stacked supplies against the right.
  void narrow_section(const Frame& f) {
    const double wall = hw_ + kIntoRock, w = kNarrowHalfWidth;
    CourseFeature& d =
        describe(CourseFeatureKind::kNarrowSection, f, {kNarrowX, 0.0, 0.5 * kNarrowRightHeight},
                 {kNarrowHalfLength, w, 0.5 * kNarrowRightHeight});
    d.clear_width_m = 2.0 * w;
    d.obstacles.push_back(add(box(f, kNarrowX, w, wall, 0.0, kNarrowLeftHeight, kNarrowHalfLength,
                                  Material::kEquipment)));
    d.obstacles.push_back(add(box(f, kNarrowX, -wall, -w, 0.0, kNarrowRightHeight,
                                  kNarrowHalfLength, Material::kEquipment)));
  }

  void hanging_cable(const Frame& f) {
    const double top = height_ - 0.03;
    CourseFeature& d =
        describe(CourseFeatureKind::kHangingCable, f, {kCableX, 0.0, 0.5 * (kCableBottom + top)},
                 {kCableRadius, kCableRadius, 0.5 * (top - kCableBottom)});
    d.clearance_m = kCableBottom;
    d.obstacles.push_back(
        add({Obstacle::Shape::kCapsule, Material::kCable, f.at(kCableX, 0.0, top),
             f.at(kCableX, 0.0, kCableBottom + kCableRadius), kCableRadius, 0.0}));
  }

  void low_roof(const Frame& f) {
    CourseFeature& d =
        describe(CourseFeatureKind::kLowRoof, f, {kLowRoofX, 0.0, 0.5 * (kLowRoofBottom + height_)},
                 {kLowRoofHalfLength, hw_, 0.5 * (height_ - kLowRoofBottom)});
    d.clearance_m = kLowRoofBottom;
    d.obstacles.push_back(add(box(f, kLowRoofX, -hw_ - kIntoRock, hw_ + kIntoRock, kLowRoofBottom,
                                  height_ + kIntoRock, kLowRoofHalfLength, Material::kRock)));
  }

  // A wall of rock across the dead-end branch with boulders heaped in front of it.
  void rock_pile(const Frame& f, const CourseLayout& layout) {
    const double x = layout.junction_s_m + hw_ + kPileGap + kPileHalfThickness;
    CourseFeature& d = describe(CourseFeatureKind::kRockPile, f, {x, 0.0, 0.5 * height_},
                                {kPileHalfThickness, hw_, 0.5 * height_});
    d.route_s_m = layout.junction_s_m;
    d.on_route = false;
    d.obstacles.push_back(add(box(f, x, -hw_ - kIntoRock, hw_ + kIntoRock, -kIntoRock,
                                  height_ + kIntoRock, kPileHalfThickness, Material::kRockPile)));
    const double face = x - kPileHalfThickness;
    const std::array<Eigen::Vector3d, 5> boulders = {
        Eigen::Vector3d(0.25, -0.65, 0.1), Eigen::Vector3d(0.25, 0.0, 0.1),
        Eigen::Vector3d(0.25, 0.65, 0.1), Eigen::Vector3d(0.2, -0.35, 1.4),
        Eigen::Vector3d(0.2, 0.35, 1.4)};
    for (std::size_t k = 0; k < boulders.size(); ++k) {
      const double u = unit_float(hash_key(seed_, 0xc0, k));
      const double r = k < 3 ? 0.75 + 0.2 * u : 0.55 + 0.15 * u;
      const Eigen::Vector3d& b = boulders[k];
      d.obstacles.push_back(
          add({Obstacle::Shape::kSphere, Material::kRockPile,
               f.at(face + b.x(), b.y() * hw_, b.z()), Eigen::Vector3d::Zero(), r, 0.0}));
    }
    const double back = x + kPileHalfThickness, end = layout.junction_s_m + layout.dead_end_m;
    const double inner = hw_ - ribs_.depth_m;
    CourseFeature& pocket =
        describe(CourseFeatureKind::kDeadEnd, f, {0.5 * (back + end), 0.0, 0.5 * height_},
                 {0.5 * (end - back), inner, 0.5 * height_});
    pocket.route_s_m = layout.junction_s_m;
    pocket.on_route = false;
  }

  void ramp(const Frame& f) {
    const double run = kRampRise / kRampGrade, half_top = 0.5 * kRampTop;
    const double half_base = half_top + run;
    CourseFeature& d = describe(CourseFeatureKind::kRamp, f, {kRampX, 0.0, 0.5 * kRampRise},
                                {half_base, hw_, 0.5 * kRampRise});
    d.rise_m = kRampRise;
    d.slope_length_m = run;
    d.top_length_m = kRampTop;
    // The slopes continue below the floor to the bottom face, which lies in the rock.
    Obstacle o{Obstacle::Shape::kRamp,
               Material::kFloor,
               f.at(kRampX, 0.0, 0.5 * (kRampRise - kIntoRock)),
               Eigen::Vector3d(half_base + kIntoRock / kRampGrade, hw_ + kIntoRock,
                               0.5 * (kRampRise + kIntoRock)),
               0.0,
               f.yaw(),
               half_top};
    d.obstacles.push_back(add(o));
  }

  void step(const Frame& f) {
    const double half = 0.5 * kStepLength;
    CourseFeature& d = describe(CourseFeatureKind::kStep, f, {kStepX, 0.0, 0.5 * kStepRise},
                                {half, hw_, 0.5 * kStepRise});
    d.rise_m = kStepRise;
    d.top_length_m = kStepLength;
    d.obstacles.push_back(add(box(f, kStepX, -hw_ - kIntoRock, hw_ + kIntoRock, -kIntoRock,
                                  kStepRise, half, Material::kFloor)));
  }

  double hw_, height_;
  RibProfile ribs_;
  std::uint64_t seed_;
  std::vector<Obstacle>& obstacles_;
  std::vector<CourseFeature>& features_;
};

}  // namespace

void place_course(const CourseLayout& layout, const CrossSection& section, const RibProfile& ribs,
                  std::uint64_t seed, std::vector<Obstacle>& obstacles,
                  std::vector<CourseFeature>& features) {
  Placer placer(section, ribs, seed, obstacles, features);
  const Eigen::Vector2d x_axis = Eigen::Vector2d::UnitX();
  placer.first_leg({Eigen::Vector2d::Zero(), x_axis, perpendicular(x_axis), 0.0}, layout);
  const Eigen::Vector2d axis = layout.second_axis();
  placer.second_leg({layout.junction_xy(), axis, perpendicular(axis), layout.junction_s_m});
}

}  // namespace detail

}  // namespace minemap::sim
