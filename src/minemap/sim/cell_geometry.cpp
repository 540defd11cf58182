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
      return n * (1.0 / n.norm());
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

}  // namespace minemap::sim::detail
