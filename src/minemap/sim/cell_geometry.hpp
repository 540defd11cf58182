#pragma once
// Closed-form geometry of one roadway cell in its local frame: the interval a
// line spends inside the cross-section prism, inside distances, and the steel
// ribs lining it. Internal to the sim module (world.cpp and its tests).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

#include "minemap/core/fast_math.hpp"
#include "minemap/sim/world.hpp"

namespace minemap::sim::detail {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

enum class Face : std::uint8_t { kNone, kStart, kEnd, kLeft, kRight, kFloor, kRoof, kArch };

[[nodiscard]] SectionShape section_shape(const CrossSection& section);
// The same section moved inwards by depth_m on walls and roof (the floor stays).
[[nodiscard]] SectionShape shrunk(const SectionShape& shape, double depth_m);

struct LocalRay {
  double ox, oy, oz, dx, dy, dz;
  double inv_dy, inv_dz;  // 1 / dy and 1 / dz (infinite where 0): one division for both walls
};

[[nodiscard]] inline Eigen::Vector2d perpendicular(const Eigen::Vector2d& axis) {
  return {-axis.y(), axis.x()};
}

[[nodiscard]] inline LocalRay to_local(const Cell& cell, const Eigen::Vector3d& origin,
                                       const Eigen::Vector3d& direction) {
  const Eigen::Vector2d rel = origin.head<2>() - cell.origin_xy;
  const Eigen::Vector2d perp = perpendicular(cell.axis_xy);
  const Eigen::Vector2d d = direction.head<2>();
  const double dy = d.dot(perp);
  return {rel.dot(cell.axis_xy), rel.dot(perp), origin.z(),         d.dot(cell.axis_xy), dy,
          direction.z(),         1.0 / dy,      1.0 / direction.z()};
}

struct Interval {
  double lo = -kInf;
  double hi = kInf;
  Face hi_face = Face::kNone;
  [[nodiscard]] bool empty() const { return !(lo <= hi); }
};

// Keeps the part of the line where a + b t >= 0; inv_b = 1 / b.
inline void clip(double a, double b, double inv_b, Face face, Interval& interval) {
  if (b > 0.0) {
    interval.lo = std::max(interval.lo, -a * inv_b);
  } else if (b < 0.0) {
    const double t = -a * inv_b;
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
[[nodiscard]] inline Interval section_interval(const SectionShape& shape, const LocalRay& ray,
                                               Interval interval, bool with_floor) {
  clip(shape.half_width - ray.oy, -ray.dy, -ray.inv_dy, Face::kLeft, interval);
  clip(shape.half_width + ray.oy, ray.dy, ray.inv_dy, Face::kRight, interval);
  if (with_floor) clip(ray.oz, ray.dz, ray.inv_dz, Face::kFloor, interval);
  if (!shape.arched) {
    clip(shape.height - ray.oz, -ray.dz, -ray.inv_dz, Face::kRoof, interval);
    return interval;
  }
  if (interval.empty()) return interval;
  // Inside the walls the section is {z <= centre} united with the arch circle.
  Interval below = interval;
  clip(shape.arch_center_z - ray.oz, -ray.dz, -ray.inv_dz, Face::kArch, below);
  Interval circle = interval;
  const double oz = ray.oz - shape.arch_center_z;
  const double a = ray.dy * ray.dy + ray.dz * ray.dz;
  const double b = ray.oy * ray.dy + oz * ray.dz;
  const double c = ray.oy * ray.oy + oz * oz - shape.arch_radius * shape.arch_radius;
  if (a < 1e-18) {
    if (c > 0.0) circle.lo = kInf;
  } else {
    const double disc = b * b - a * c;
    if (disc < 0.0) {
      circle.lo = kInf;
    } else {
      const double root = std::sqrt(disc), inv_a = 1.0 / a;
      circle.lo = std::max(circle.lo, (-b - root) * inv_a);
      const double t_out = (-b + root) * inv_a;
      if (t_out < circle.hi) {
        circle.hi = t_out;
        circle.hi_face = Face::kArch;
      }
    }
  }
  if (below.empty()) return circle;
  if (circle.empty()) return below;
  Interval both;
  both.lo = std::min(below.lo, circle.lo);
  if (circle.hi >= below.hi) {
    both.hi = circle.hi;
    both.hi_face = circle.hi_face;
  } else {
    both.hi = below.hi;
    both.hi_face = below.hi_face;
  }
  return both;
}

// The interval inside the whole cell (end planes included).
[[nodiscard]] inline Interval cell_interval(const Cell& cell, const SectionShape& shape,
                                            const Eigen::Vector3d& origin,
                                            const Eigen::Vector3d& direction,
                                            const LocalRay& local) {
  Interval interval;
  const Eigen::Vector2d o = origin.head<2>();
  const Eigen::Vector2d d = direction.head<2>();
  const double start = cell.start_normal_xy.dot(d), end = cell.end_normal_xy.dot(d);
  // Both reciprocals from one division unless a plane is parallel to the ray.
  const double product = start * end;
  double inv_start = 0.0, inv_end = 0.0;
  if (std::abs(product) > 1e-200) {
    const double inv = 1.0 / product;
    inv_start = end * inv;
    inv_end = start * inv;
  } else {
    inv_start = 1.0 / start;
    inv_end = 1.0 / end;
  }
  clip(cell.start_normal_xy.dot(o - cell.start_point_xy), start, inv_start, Face::kStart, interval);
  clip(cell.end_normal_xy.dot(o - cell.end_point_xy), end, inv_end, Face::kEnd, interval);
  if (interval.empty()) return interval;
  return section_interval(shape, local, interval, true);
}

// Unit normal (world, facing the free space) of a face at a local point.
[[nodiscard]] Eigen::Vector3d face_normal(const Cell& cell, const SectionShape& shape, Face face,
                                          double y, double z);

// Positive inside the section (lower bound of the distance to its boundary).
[[nodiscard]] double section_inside_distance(const SectionShape& shape, double y, double z,
                                             bool with_floor);
// Whether the point lies inside the cell or within eps of it (cheap: no roots).
[[nodiscard]] inline bool cell_contains(const Cell& cell, const SectionShape& shape,
                                        const Eigen::Vector3d& point, double eps) {
  const Eigen::Vector2d p = point.head<2>();
  if (cell.start_normal_xy.dot(p - cell.start_point_xy) < -eps ||
      cell.end_normal_xy.dot(p - cell.end_point_xy) < -eps) {
    return false;
  }
  const double y = (p - cell.origin_xy).dot(perpendicular(cell.axis_xy)), z = point.z();
  if (std::abs(y) > shape.half_width + eps || z < -eps || z > shape.height + eps) return false;
  if (!shape.arched || z <= shape.arch_center_z) return true;
  const double r = shape.arch_radius + eps, dz = z - shape.arch_center_z;
  return y * y + dz * dz <= r * r;
}
[[nodiscard]] double cell_inside_distance(const Cell& cell, const SectionShape& shape,
                                          const Eigen::Vector3d& point);

[[nodiscard]] inline int rib_count(const Cell& cell) {
  if (cell.rib_spacing_m <= 0.0 || cell.rib_last_m < cell.rib_first_m) return 0;
  return static_cast<int>(
             fast_floor((cell.rib_last_m - cell.rib_first_m) / cell.rib_spacing_m + 1e-9)) +
         1;
}

[[nodiscard]] inline RibLayout rib_layout(const Cell& cell) {
  const int count = rib_count(cell);
  return {count, count > 0 ? 1.0 / cell.rib_spacing_m : 0.0};
}

// Signed distance to the ribs of the cell (positive outside them).
[[nodiscard]] double rib_distance(const Cell& cell, const SectionShape& outer,
                                  const SectionShape& inner, const RibProfile& ribs,
                                  const Eigen::Vector3d& point);

// Index of the rib whose band contains x, or -1.
[[nodiscard]] inline int rib_at(const Cell& cell, const RibLayout& layout, double half_thickness,
                                double x) {
  const double k = fast_round((x - cell.rib_first_m) * layout.inv_spacing);
  if (k < 0.0 || k > layout.count - 1) return -1;
  return std::abs(x - (cell.rib_first_m + k * cell.rib_spacing_m)) <= half_thickness
             ? static_cast<int>(k)
             : -1;
}

// The first rib surface the ray meets for t in [t_begin, t_end); updates hit.
inline bool cast_ribs(const Cell& cell, const RibLayout& layout, const SectionShape& inner,
                      const RibProfile& ribs, const LocalRay& ray, double t_begin, double t_end,
                      Hit& hit) {
  const int count = layout.count;
  if (count == 0) return false;
  // A ray that leaves the cell inside the rib-free core never crossed the rib layer.
  const double yx = ray.oy + ray.dy * t_end, zx = ray.oz + ray.dz * t_end;
  if (std::abs(yx) < inner.half_width && zx < inner.height &&
      (!inner.arched || zx <= inner.arch_center_z ||
       yx * yx + (zx - inner.arch_center_z) * (zx - inner.arch_center_z) <
           inner.arch_radius * inner.arch_radius)) {
    return false;
  }
  const Interval inside = section_interval(inner, ray, Interval{}, false);
  const double t_inner = inside.empty() ? -kInf : inside.hi;
  const double t_layer = std::max(t_begin, t_inner);
  if (!(t_layer < t_end)) return false;
  const double half = 0.5 * ribs.thickness_m;
  const double x = ray.ox + ray.dx * t_layer;
  if (rib_at(cell, layout, half, x) >= 0) {
    hit.t = t_layer;
    hit.material = Material::kSteel;
    hit.normal = face_normal(cell, inner, inside.hi_face, ray.oy + ray.dy * t_layer,
                             ray.oz + ray.dz * t_layer);
    return true;
  }
  // Between two ribs: the ray may meet the side face of the next one.
  double face_x = 0.0, sign = 0.0;
  if (ray.dx > 1e-12) {
    const double k =
        std::max(0.0, fast_floor((x + half - cell.rib_first_m) * layout.inv_spacing) + 1);
    if (k > count - 1) return false;
    face_x = cell.rib_first_m + k * cell.rib_spacing_m - half;
    sign = -1.0;
  } else if (ray.dx < -1e-12) {
    const double k = std::min(static_cast<double>(count - 1),
                              fast_ceil((x - half - cell.rib_first_m) * layout.inv_spacing) - 1);
    if (k < 0.0) return false;
    face_x = cell.rib_first_m + k * cell.rib_spacing_m + half;
    sign = 1.0;
  } else {
    return false;
  }
  const double t_face = (face_x - ray.ox) / ray.dx;
  if (!(t_face < t_end) || t_face < t_layer) return false;
  hit.t = t_face;
  hit.material = Material::kSteel;
  hit.normal = Eigen::Vector3d(sign * cell.axis_xy.x(), sign * cell.axis_xy.y(), 0.0);
  return true;
}

}  // namespace minemap::sim::detail
