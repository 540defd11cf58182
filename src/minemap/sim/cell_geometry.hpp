#pragma once
// Closed-form geometry of one roadway cell in its local frame: the interval a
// line spends inside the cross-section prism, inside distances, and the steel
// ribs lining it. Internal to the sim module (world.cpp and its tests).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

#include "minemap/sim/fast_math.hpp"
#include "minemap/sim/world.hpp"

namespace minemap::sim::detail {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

enum class Face : std::uint8_t { kNone, kStart, kEnd, kLeft, kRight, kFloor, kRoof, kArch };

[[nodiscard]] SectionShape section_shape(const CrossSection& section);
// The same section moved inwards by depth_m on walls and roof (the floor stays).
[[nodiscard]] SectionShape shrunk(const SectionShape& shape, double depth_m);

struct LocalRay {
  double ox, oy, oz, dx, dy, dz;
};

[[nodiscard]] inline Eigen::Vector2d perpendicular(const Eigen::Vector2d& axis) {
  return {-axis.y(), axis.x()};
}

[[nodiscard]] inline LocalRay to_local(const Cell& cell, const Eigen::Vector3d& origin,
                                       const Eigen::Vector3d& direction) {
  const Eigen::Vector2d rel = origin.head<2>() - cell.origin_xy;
  const Eigen::Vector2d perp = perpendicular(cell.axis_xy);
  const Eigen::Vector2d d = direction.head<2>();
  return {rel.dot(cell.axis_xy), rel.dot(perp), origin.z(),
          d.dot(cell.axis_xy),   d.dot(perp),   direction.z()};
}

struct Interval {
  double lo = -kInf;
  double hi = kInf;
  Face hi_face = Face::kNone;
  [[nodiscard]] bool empty() const { return !(lo <= hi); }
};

// Keeps the part of the line where a + b t >= 0.
inline void clip(double a, double b, Face face, Interval& interval) {
  if (b > 0.0) {
    interval.lo = std::max(interval.lo, -a / b);
  } else if (b < 0.0) {
    const double t = -a / b;
    if (t < interval.hi) {
      interval.hi = t;
      interval.hi_face = face;
    }
  } else if (a < 0.0) {
    interval.lo = kInf;
    interval.hi = -kInf;
  }
}

// The line's interval inside the section prism, intersected with `interval`.
[[nodiscard]] Interval section_interval(const SectionShape& shape, const LocalRay& ray,
                                        Interval interval, bool with_floor);

// The interval inside the whole cell (end planes included).
[[nodiscard]] Interval cell_interval(const Cell& cell, const SectionShape& shape,
                                     const Eigen::Vector3d& origin,
                                     const Eigen::Vector3d& direction, const LocalRay& local);

// Unit normal (world, facing the free space) of a face at a local point.
[[nodiscard]] Eigen::Vector3d face_normal(const Cell& cell, const SectionShape& shape, Face face,
                                          double y, double z);

// Positive inside the section (lower bound of the distance to its boundary).
[[nodiscard]] double section_inside_distance(const SectionShape& shape, double y, double z,
                                             bool with_floor);
// Whether the point lies inside the cell or within eps of it (cheap: no roots).
[[nodiscard]] bool cell_contains(const Cell& cell, const SectionShape& shape,
                                 const Eigen::Vector3d& point, double eps);
[[nodiscard]] double cell_inside_distance(const Cell& cell, const SectionShape& shape,
                                          const Eigen::Vector3d& point);

[[nodiscard]] inline int rib_count(const Cell& cell) {
  if (cell.rib_spacing_m <= 0.0 || cell.rib_last_m < cell.rib_first_m) return 0;
  return static_cast<int>(
             fast_floor((cell.rib_last_m - cell.rib_first_m) / cell.rib_spacing_m + 1e-9)) +
         1;
}

// Signed distance to the ribs of the cell (positive outside them).
[[nodiscard]] double rib_distance(const Cell& cell, const SectionShape& outer,
                                  const SectionShape& inner, const RibProfile& ribs,
                                  const Eigen::Vector3d& point);

// The first rib surface the ray meets for t in [t_begin, t_end); updates hit.
bool cast_ribs(const Cell& cell, const SectionShape& inner, const RibProfile& ribs,
               const LocalRay& ray, double t_begin, double t_end, Hit& hit);

}  // namespace minemap::sim::detail
