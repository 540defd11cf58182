#include "minemap/sim/cell_geometry.hpp"

namespace minemap::sim::detail {

SectionShape section_shape(const CrossSection& section) {
  SectionShape shape;
  shape.half_width = 0.5 * section.width_m;
  shape.height = section.height_m;
  shape.arched = section.arched();
  if (shape.arched) {
    // The circle through both springing points and the crown.
    const double rise = section.height_m - section.wall_height_m;
    const double hw = shape.half_width;
    shape.arch_radius = (hw * hw + rise * rise) / (2.0 * rise);
    shape.arch_center_z = section.height_m - shape.arch_radius;
    shape.springing_z = section.wall_height_m;
  }
  return shape;
}

SectionShape shrunk(const SectionShape& shape, double depth_m) {
  SectionShape inner = shape;
  inner.half_width -= depth_m;
  inner.height -= depth_m;
  if (inner.arched) {
    inner.arch_radius -= depth_m;
    const double hw = inner.half_width;
    inner.springing_z =
        inner.arch_center_z + std::sqrt(inner.arch_radius * inner.arch_radius - hw * hw);
  }
  return inner;
}

Interval section_interval(const SectionShape& shape, const LocalRay& ray, Interval interval,
                          bool with_floor) {
  clip(shape.half_width - ray.oy, -ray.dy, Face::kLeft, interval);
  clip(shape.half_width + ray.oy, ray.dy, Face::kRight, interval);
  if (with_floor) clip(ray.oz, ray.dz, Face::kFloor, interval);
  if (!shape.arched) {
    clip(shape.height - ray.oz, -ray.dz, Face::kRoof, interval);
    return interval;
  }
  if (interval.empty()) return interval;
  // Inside the walls the section is {z <= centre} united with the arch circle.
  Interval below = interval;
  clip(shape.arch_center_z - ray.oz, -ray.dz, Face::kArch, below);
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
      const double root = std::sqrt(disc);
      circle.lo = std::max(circle.lo, (-b - root) / a);
      const double t_out = (-b + root) / a;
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

Interval cell_interval(const Cell& cell, const SectionShape& shape, const Eigen::Vector3d& origin,
                       const Eigen::Vector3d& direction, const LocalRay& local) {
  Interval interval;
  const Eigen::Vector2d o = origin.head<2>();
  const Eigen::Vector2d d = direction.head<2>();
  clip(cell.start_normal_xy.dot(o - cell.start_point_xy), cell.start_normal_xy.dot(d), Face::kStart,
       interval);
  clip(cell.end_normal_xy.dot(o - cell.end_point_xy), cell.end_normal_xy.dot(d), Face::kEnd,
       interval);
  if (interval.empty()) return interval;
  return section_interval(shape, local, interval, true);
}

Eigen::Vector3d face_normal(const Cell& cell, const SectionShape& shape, Face face, double y,
                            double z) {
  const Eigen::Vector2d perp = perpendicular(cell.axis_xy);
  switch (face) {
    case Face::kStart:
      return {cell.start_normal_xy.x(), cell.start_normal_xy.y(), 0.0};
    case Face::kEnd:
      return {cell.end_normal_xy.x(), cell.end_normal_xy.y(), 0.0};
    case Face::kLeft:
      return {-perp.x(), -perp.y(), 0.0};
    case Face::kRight:
      return {perp.x(), perp.y(), 0.0};
    case Face::kFloor:
      return Eigen::Vector3d::UnitZ();
    case Face::kRoof:
      return -Eigen::Vector3d::UnitZ();
    case Face::kArch: {
      const Eigen::Vector3d n(-y * perp.x(), -y * perp.y(), -(z - shape.arch_center_z));
      return n.normalized();
    }
    case Face::kNone:
      break;
  }
  return Eigen::Vector3d::UnitZ();
}

double section_inside_distance(const SectionShape& shape, double y, double z, bool with_floor) {
  double d = shape.half_width - std::abs(y);
  if (with_floor) d = std::min(d, z);
  if (!shape.arched) return std::min(d, shape.height - z);
  const double rho = std::hypot(y, z - shape.arch_center_z);
  if (z > shape.arch_center_z) return std::min(d, shape.arch_radius - rho);
  // Below the circle's centre the arch is at least this far away.
  return std::min(d, std::max(std::abs(shape.arch_radius - rho), shape.springing_z - z));
}

bool cell_contains(const Cell& cell, const SectionShape& shape, const Eigen::Vector3d& point,
                   double eps) {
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

double cell_inside_distance(const Cell& cell, const SectionShape& shape,
                            const Eigen::Vector3d& point) {
  const Eigen::Vector2d p = point.head<2>();
  const double ends = std::min(cell.start_normal_xy.dot(p - cell.start_point_xy),
                               cell.end_normal_xy.dot(p - cell.end_point_xy));
  const double y = (p - cell.origin_xy).dot(perpendicular(cell.axis_xy));
  return std::min(ends, section_inside_distance(shape, y, point.z(), true));
}

double rib_distance(const Cell& cell, const SectionShape& outer, const SectionShape& inner,
                    const RibProfile& ribs, const Eigen::Vector3d& point) {
  const int count = rib_count(cell);
  if (count == 0) return kInf;
  const Eigen::Vector2d rel = point.head<2>() - cell.origin_xy;
  const double x = rel.dot(cell.axis_xy);
  const double y = rel.dot(perpendicular(cell.axis_xy));
  const double k = std::clamp(fast_round((x - cell.rib_first_m) / cell.rib_spacing_m), 0.0,
                              static_cast<double>(count - 1));
  const double band =
      std::abs(x - (cell.rib_first_m + k * cell.rib_spacing_m)) - 0.5 * ribs.thickness_m;
  return std::max({band, -section_inside_distance(outer, y, point.z(), true),
                   section_inside_distance(inner, y, point.z(), false)});
}

namespace {

// Index of the rib whose band contains x, or -1.
int rib_at(const Cell& cell, int count, double half_thickness, double x) {
  const double k = fast_round((x - cell.rib_first_m) / cell.rib_spacing_m);
  if (k < 0.0 || k > count - 1) return -1;
  return std::abs(x - (cell.rib_first_m + k * cell.rib_spacing_m)) <= half_thickness
             ? static_cast<int>(k)
             : -1;
}

}  // namespace

bool cast_ribs(const Cell& cell, const SectionShape& inner, const RibProfile& ribs,
               const LocalRay& ray, double t_begin, double t_end, Hit& hit) {
  const int count = rib_count(cell);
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
  if (rib_at(cell, count, half, x) >= 0) {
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
        std::max(0.0, fast_floor((x + half - cell.rib_first_m) / cell.rib_spacing_m) + 1);
    if (k > count - 1) return false;
    face_x = cell.rib_first_m + k * cell.rib_spacing_m - half;
    sign = -1.0;
  } else if (ray.dx < -1e-12) {
    const double k = std::min(static_cast<double>(count - 1),
                              fast_ceil((x - half - cell.rib_first_m) / cell.rib_spacing_m) - 1);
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
