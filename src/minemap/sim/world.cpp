#include "minemap/sim/world.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "minemap/sim/cell_geometry.hpp"

namespace minemap::sim {

using detail::kInf;

namespace {

Eigen::Vector3d rotate_z(const Eigen::Vector3d& v, double cos_a, double sin_a) {
  return {cos_a * v.x() - sin_a * v.y(), sin_a * v.x() + cos_a * v.y(), v.z()};
}

// The four floor corners of a cell's footprint (walls meet end planes).
std::array<Eigen::Vector2d, 4> footprint(const Cell& cell) {
  const Eigen::Vector2d perp = detail::perpendicular(cell.axis_xy);
  const double hw = 0.5 * cell.section.width_m;
  std::array<Eigen::Vector2d, 4> corners;
  int i = 0;
  for (const auto& [point, normal] : {std::pair{cell.start_point_xy, cell.start_normal_xy},
                                      std::pair{cell.end_point_xy, cell.end_normal_xy}}) {
    for (const double y : {-hw, hw}) {
      const double x =
          (normal.dot(point - cell.origin_xy) - y * normal.dot(perp)) / normal.dot(cell.axis_xy);
      corners[static_cast<std::size_t>(i++)] = cell.origin_xy + x * cell.axis_xy + y * perp;
    }
  }
  return corners;
}

// Separating-axis test of two convex quadrilaterals, with a small tolerance.
bool footprints_overlap(const std::array<Eigen::Vector2d, 4>& a,
                        const std::array<Eigen::Vector2d, 4>& b) {
  // footprint() lists corners as start(-y, +y), end(-y, +y): reorder into a cycle.
  constexpr std::array<std::size_t, 4> cycle = {0, 1, 3, 2};
  for (const auto* quad : {&a, &b}) {
    for (std::size_t k = 0; k < 4; ++k) {
      const Eigen::Vector2d edge = (*quad)[cycle[(k + 1) % 4]] - (*quad)[cycle[k]];
      const Eigen::Vector2d axis(-edge.y(), edge.x());
      double a_lo = kInf, a_hi = -kInf, b_lo = kInf, b_hi = -kInf;
      for (std::size_t m = 0; m < 4; ++m) {
        a_lo = std::min(a_lo, axis.dot(a[m])), a_hi = std::max(a_hi, axis.dot(a[m]));
        b_lo = std::min(b_lo, axis.dot(b[m])), b_hi = std::max(b_hi, axis.dot(b[m]));
      }
      const double tolerance = 0.01 * axis.norm();
      if (a_hi < b_lo - tolerance || b_hi < a_lo - tolerance) return false;
    }
  }
  return true;
}

void hit_sphere(const Eigen::Vector3d& center, double radius, const Eigen::Vector3d& o,
                const Eigen::Vector3d& d, Material material, Hit& hit) {
  const Eigen::Vector3d oc = o - center;
  const double b = oc.dot(d);
  const double h = b * b - (oc.squaredNorm() - radius * radius);
  if (h < 0.0) return;
  const double t = -b - std::sqrt(h);
  if (t <= 1e-9 || t >= hit.t) return;
  hit.t = t;
  hit.normal = (o + t * d - center) / radius;
  hit.material = material;
}

void hit_capsule(const Obstacle& c, const Eigen::Vector3d& o, const Eigen::Vector3d& d, Hit& hit) {
  const Eigen::Vector3d ba = c.b - c.a, oa = o - c.a;
  const double baba = ba.squaredNorm(), bard = ba.dot(d), baoa = ba.dot(oa);
  const double rdoa = d.dot(oa), oaoa = oa.squaredNorm(), r = c.radius_m;
  const double a = baba - bard * bard;
  const double b = baba * rdoa - baoa * bard;
  const double cc = baba * oaoa - baoa * baoa - r * r * baba;
  const double h = b * b - a * cc;
  if (h < 0.0) return;
  if (a > 1e-12) {
    const double t = (-b - std::sqrt(h)) / a;
    const double y = baoa + t * bard;
    if (y > 0.0 && y < baba) {
      if (t > 1e-9 && t < hit.t) {
        const Eigen::Vector3d p = o + t * d;
        hit.t = t;
        hit.normal = (p - (c.a + ba * (y / baba))).normalized();
        hit.material = c.material;
      }
      return;
    }
    hit_sphere(y <= 0.0 ? c.a : c.b, r, o, d, c.material, hit);
    return;
  }
  hit_sphere(c.a, r, o, d, c.material, hit);
  hit_sphere(c.b, r, o, d, c.material, hit);
}

void hit_box(const Obstacle& box, double ca, double sa, const Eigen::Vector3d& o,
             const Eigen::Vector3d& d, Hit& hit) {
  const Eigen::Vector3d p = rotate_z(o - box.a, ca, -sa);
  const Eigen::Vector3d dir = rotate_z(d, ca, -sa);
  double t_near = -kInf, t_far = kInf;
  int axis = 0;
  for (int i = 0; i < 3; ++i) {
    const double e = box.b[i];
    if (std::abs(dir[i]) < 1e-15) {
      if (std::abs(p[i]) > e) return;
      continue;
    }
    double t1 = (-e - p[i]) / dir[i], t2 = (e - p[i]) / dir[i];
    if (t1 > t2) std::swap(t1, t2);
    if (t1 > t_near) {
      t_near = t1;
      axis = i;
    }
    t_far = std::min(t_far, t2);
  }
  if (t_near > t_far || t_near <= 1e-9 || t_near >= hit.t) return;
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  n[axis] = dir[axis] > 0.0 ? -1.0 : 1.0;
  hit.t = t_near;
  hit.normal = rotate_z(n, ca, sa);
  hit.material = box.material;
}

// A ramp's faces in its local frame, n . p <= d with n unit: -y, +y, bottom, top,
// then the slopes at -x and +x.
struct RampPlanes {
  std::array<Eigen::Vector3d, 6> n;
  std::array<double, 6> d;
};

RampPlanes ramp_planes(const Obstacle& ramp) {
  const Eigen::Vector3d& e = ramp.b;
  const double run = e.x() - ramp.top_half_length_m, rise = 2.0 * e.z();
  const double length = std::hypot(run, rise);
  // The slope through (e.x, -e.z) and (top_half_length, e.z), facing outwards.
  const double nx = rise / length, nz = run / length, d = nx * e.x() - nz * e.z();
  return {{Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 0, -1),
           Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(-nx, 0, nz), Eigen::Vector3d(nx, 0, nz)},
          {e.y(), e.y(), e.z(), e.z(), d, d}};
}

void hit_ramp(const Obstacle& ramp, double ca, double sa, const Eigen::Vector3d& o,
              const Eigen::Vector3d& d, Hit& hit) {
  const Eigen::Vector3d p = rotate_z(o - ramp.a, ca, -sa);
  const Eigen::Vector3d dir = rotate_z(d, ca, -sa);
  const RampPlanes planes = ramp_planes(ramp);
  double t_near = -kInf, t_far = kInf;
  std::size_t face = 0;
  for (std::size_t i = 0; i < 6; ++i) {
    const double gap = planes.d[i] - planes.n[i].dot(p), rate = planes.n[i].dot(dir);
    if (std::abs(rate) < 1e-15) {
      if (gap < 0.0) return;
      continue;
    }
    const double t = gap / rate;
    if (rate < 0.0) {
      if (t > t_near) {
        t_near = t;
        face = i;
      }
    } else {
      t_far = std::min(t_far, t);
    }
  }
  if (t_near > t_far || t_near <= 1e-9 || t_near >= hit.t) return;
  hit.t = t_near;
  hit.normal = rotate_z(planes.n[face], ca, sa);
  hit.material = ramp.material;
}

double segment_distance(const Eigen::Vector2d& q, const Eigen::Vector2d& a,
                        const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double h = std::clamp((q - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (q - a - h * ab).norm();
}

// Exact: the trapezoid's 2D signed distance in (|x|, z), extruded along y.
double ramp_distance(const Obstacle& ramp, const Eigen::Vector3d& point) {
  const Eigen::Vector3d p =
      rotate_z(point - ramp.a, std::cos(ramp.yaw_rad), -std::sin(ramp.yaw_rad));
  const Eigen::Vector2d q(std::abs(p.x()), p.z());
  const double hz = ramp.b.z(), top = ramp.top_half_length_m;
  const Eigen::Vector2d bottom_end(ramp.b.x(), -hz), top_end(top, hz);
  double d =
      std::min({segment_distance(q, {0.0, -hz}, bottom_end),
                segment_distance(q, bottom_end, top_end), segment_distance(q, top_end, {0.0, hz})});
  const RampPlanes planes = ramp_planes(ramp);
  const Eigen::Vector3d slope = planes.n[5];
  if (std::abs(q.y()) <= hz && slope.x() * q.x() + slope.z() * q.y() <= planes.d[5]) d = -d;
  const Eigen::Vector2d w(d, std::abs(p.y()) - ramp.b.y());
  return std::min(std::max(w.x(), w.y()), 0.0) + w.cwiseMax(0.0).norm();
}

}  // namespace

std::pair<Eigen::Vector3d, Eigen::Vector3d> obstacle_bounds(const Obstacle& o) {
  switch (o.shape) {
    case Obstacle::Shape::kSphere:
      return {o.a.array() - o.radius_m, o.a.array() + o.radius_m};
    case Obstacle::Shape::kCapsule:
      return {o.a.cwiseMin(o.b).array() - o.radius_m, o.a.cwiseMax(o.b).array() + o.radius_m};
    case Obstacle::Shape::kBox:
    case Obstacle::Shape::kRamp: {
      const double ca = std::abs(std::cos(o.yaw_rad)), sa = std::abs(std::sin(o.yaw_rad));
      const Eigen::Vector3d e(ca * o.b.x() + sa * o.b.y(), sa * o.b.x() + ca * o.b.y(), o.b.z());
      return {o.a - e, o.a + e};
    }
  }
  return {o.a, o.a};
}

double obstacle_distance(const Obstacle& o, const Eigen::Vector3d& point) {
  switch (o.shape) {
    case Obstacle::Shape::kSphere:
      return (point - o.a).norm() - o.radius_m;
    case Obstacle::Shape::kCapsule: {
      const Eigen::Vector3d ba = o.b - o.a;
      const double h = std::clamp((point - o.a).dot(ba) / ba.squaredNorm(), 0.0, 1.0);
      return (point - o.a - h * ba).norm() - o.radius_m;
    }
    case Obstacle::Shape::kBox: {
      const Eigen::Vector3d p =
          rotate_z(point - o.a, std::cos(o.yaw_rad), -std::sin(o.yaw_rad)).cwiseAbs();
      const Eigen::Vector3d q = p - o.b;
      return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    }
    case Obstacle::Shape::kRamp:
      return ramp_distance(o, point);
  }
  return kInf;
}

World::World(std::vector<Cell> cells, std::vector<Obstacle> obstacles, std::vector<Lamp> lamps,
             RibProfile ribs)
    : cells_(std::move(cells)),
      obstacles_(std::move(obstacles)),
      lamps_(std::move(lamps)),
      ribs_(ribs) {
  for (const Cell& cell : cells_) {
    shapes_.push_back(detail::section_shape(cell.section));
    inner_shapes_.push_back(detail::shrunk(shapes_.back(), ribs_.depth_m));
    rib_layouts_.push_back(detail::rib_layout(cell));
  }
  build_index();
}

std::int64_t World::grid_key(int ix, int iy) const {
  return (static_cast<std::int64_t>(ix) << 32) ^ static_cast<std::uint32_t>(iy);
}

void World::build_index() {
  const double margin = kDistanceCap_m;
  auto insert = [this](const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, auto&& add) {
    const int x0 = static_cast<int>(std::floor(lo.x() / grid_size_m_));
    const int x1 = static_cast<int>(std::floor(hi.x() / grid_size_m_));
    const int y0 = static_cast<int>(std::floor(lo.y() / grid_size_m_));
    const int y1 = static_cast<int>(std::floor(hi.y() / grid_size_m_));
    for (int ix = x0; ix <= x1; ++ix) {
      for (int iy = y0; iy <= y1; ++iy) add(grid_[grid_key(ix, iy)]);
    }
  };
  bounds_min_ = Eigen::Vector3d::Constant(kInf);
  bounds_max_ = Eigen::Vector3d::Constant(-kInf);
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> cell_boxes;
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(kInf), hi = -lo;
    for (const Eigen::Vector2d& corner : footprint(cells_[i])) {
      lo = lo.cwiseMin(corner);
      hi = hi.cwiseMax(corner);
    }
    cell_boxes.emplace_back(lo, hi);
    bounds_min_ = bounds_min_.cwiseMin(Eigen::Vector3d(lo.x(), lo.y(), 0.0));
    bounds_max_ = bounds_max_.cwiseMax(Eigen::Vector3d(hi.x(), hi.y(), cells_[i].section.height_m));
    insert(lo.array() - margin, hi.array() + margin,
           [i](CellRange& r) { r.cells.push_back(static_cast<int>(i)); });
  }
  for (std::size_t i = 0; i < obstacles_.size(); ++i) {
    obstacle_boxes_.push_back(obstacle_bounds(obstacles_[i]));
    obstacle_yaw_.emplace_back(std::cos(obstacles_[i].yaw_rad), std::sin(obstacles_[i].yaw_rad));
    const auto& [lo, hi] = obstacle_boxes_.back();
    insert(lo.head<2>().array() - margin, hi.head<2>().array() + margin,
           [i](CellRange& r) { r.obstacles.push_back(static_cast<int>(i)); });
  }
  neighbours_.assign(cells_.size(), {});
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    std::vector<int> candidates;
    const int x0 = static_cast<int>(std::floor(cell_boxes[i].first.x() / grid_size_m_));
    const int x1 = static_cast<int>(std::floor(cell_boxes[i].second.x() / grid_size_m_));
    const int y0 = static_cast<int>(std::floor(cell_boxes[i].first.y() / grid_size_m_));
    const int y1 = static_cast<int>(std::floor(cell_boxes[i].second.y() / grid_size_m_));
    for (int ix = x0; ix <= x1; ++ix) {
      for (int iy = y0; iy <= y1; ++iy) {
        const auto it = grid_.find(grid_key(ix, iy));
        if (it == grid_.end()) continue;
        for (const int j : it->second.cells) {
          if (j == static_cast<int>(i)) continue;
          const auto& [lo, hi] = cell_boxes[static_cast<std::size_t>(j)];
          if ((lo.array() <= cell_boxes[i].second.array() + 0.01).all() &&
              (hi.array() >= cell_boxes[i].first.array() - 0.01).all() &&
              footprints_overlap(footprint(cells_[i]),
                                 footprint(cells_[static_cast<std::size_t>(j)]))) {
            candidates.push_back(j);
          }
        }
      }
    }
    std::sort(candidates.begin(), candidates.end());
    candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
    neighbours_[i] = std::move(candidates);
  }
}

const World::CellRange* World::grid_at(const Eigen::Vector3d& point) const {
  const auto it = grid_.find(grid_key(static_cast<int>(std::floor(point.x() / grid_size_m_)),
                                      static_cast<int>(std::floor(point.y() / grid_size_m_))));
  return it == grid_.end() ? nullptr : &it->second;
}

std::vector<int> World::cells_containing(const Eigen::Vector3d& point) const {
  std::vector<int> inside;
  if (const CellRange* range = grid_at(point)) {
    for (const int i : range->cells) {
      const auto k = static_cast<std::size_t>(i);
      if (detail::cell_inside_distance(cells_[k], shapes_[k], point) > 1e-9) inside.push_back(i);
    }
  }
  return inside;
}

std::vector<int> World::obstacles_near(const Eigen::Vector3d& point, double range_m) const {
  std::vector<int> near;
  const int x0 = static_cast<int>(std::floor((point.x() - range_m) / grid_size_m_));
  const int x1 = static_cast<int>(std::floor((point.x() + range_m) / grid_size_m_));
  const int y0 = static_cast<int>(std::floor((point.y() - range_m) / grid_size_m_));
  const int y1 = static_cast<int>(std::floor((point.y() + range_m) / grid_size_m_));
  for (int ix = x0; ix <= x1; ++ix) {
    for (int iy = y0; iy <= y1; ++iy) {
      const auto it = grid_.find(grid_key(ix, iy));
      if (it == grid_.end()) continue;
      for (const int i : it->second.obstacles) {
        const auto& [lo, hi] = obstacle_boxes_[static_cast<std::size_t>(i)];
        const Eigen::Vector3d gap = (lo - point).cwiseMax(point - hi).cwiseMax(0.0);
        if (gap.norm() <= range_m) near.push_back(i);
      }
    }
  }
  std::sort(near.begin(), near.end());
  near.erase(std::unique(near.begin(), near.end()), near.end());
  return near;
}

Hit World::cast_roadway(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                        std::span<const int> start_cells) const {
  int current = -1;
  detail::Interval interval;
  detail::LocalRay local{};
  interval.hi = -kInf;
  for (const int i : start_cells) {
    const auto k = static_cast<std::size_t>(i);
    const detail::LocalRay l = detail::to_local(cells_[k], origin, direction);
    const detail::Interval iv = detail::cell_interval(cells_[k], shapes_[k], origin, direction, l);
    if (iv.lo <= 1e-9 && iv.hi > interval.hi) {
      current = i;
      interval = iv;
      local = l;
    }
  }
  Hit hit;
  if (current < 0) return hit;
  double t_enter = 0.0;
  for (int step = 0; step < 4096; ++step) {
    const auto c = static_cast<std::size_t>(current);
    if (detail::cast_ribs(cells_[c], rib_layouts_[c], inner_shapes_[c], ribs_, local, t_enter,
                          interval.hi, hit)) {
      return hit;
    }
    // Continue in the neighbour that contains the exit point and reaches farthest.
    int next = -1;
    detail::Interval next_interval;
    next_interval.hi = interval.hi + 1e-7;
    detail::LocalRay next_local{};
    const Eigen::Vector3d exit_point = origin + interval.hi * direction;
    for (const int j : neighbours_[c]) {
      const auto k = static_cast<std::size_t>(j);
      if (!detail::cell_contains(cells_[k], shapes_[k], exit_point, 1e-7)) continue;
      const detail::LocalRay l = detail::to_local(cells_[k], origin, direction);
      const detail::Interval iv =
          detail::cell_interval(cells_[k], shapes_[k], origin, direction, l);
      if (iv.lo <= interval.hi + 1e-9 && iv.hi > next_interval.hi) {
        next = j;
        next_interval = iv;
        next_local = l;
      }
    }
    if (next < 0) break;
    t_enter = interval.hi;
    current = next;
    interval = next_interval;
    local = next_local;
  }
  const auto c = static_cast<std::size_t>(current);
  hit.t = interval.hi;
  const double y = local.oy + local.dy * hit.t, z = local.oz + local.dz * hit.t;
  hit.normal = detail::face_normal(cells_[c], shapes_[c], interval.hi_face, y, z);
  hit.material = interval.hi_face == detail::Face::kFloor ? Material::kFloor : Material::kRock;
  return hit;
}

void World::cast_obstacle(int index, const Eigen::Vector3d& origin,
                          const Eigen::Vector3d& direction, Hit& hit) const {
  const Obstacle& o = obstacles_[static_cast<std::size_t>(index)];
  switch (o.shape) {
    case Obstacle::Shape::kSphere:
      hit_sphere(o.a, o.radius_m, origin, direction, o.material, hit);
      break;
    case Obstacle::Shape::kCapsule:
      hit_capsule(o, origin, direction, hit);
      break;
    case Obstacle::Shape::kBox:
      hit_box(o, obstacle_yaw_[static_cast<std::size_t>(index)].x(),
              obstacle_yaw_[static_cast<std::size_t>(index)].y(), origin, direction, hit);
      break;
    case Obstacle::Shape::kRamp:
      hit_ramp(o, obstacle_yaw_[static_cast<std::size_t>(index)].x(),
               obstacle_yaw_[static_cast<std::size_t>(index)].y(), origin, direction, hit);
      break;
  }
}

Hit World::cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const {
  const std::vector<int> start = cells_containing(origin);
  Hit hit = cast_roadway(origin, direction, start);
  if (!hit.valid()) return hit;
  for (std::size_t i = 0; i < obstacles_.size(); ++i) {
    cast_obstacle(static_cast<int>(i), origin, direction, hit);
  }
  return hit;
}

// Inside distance of cell k continued through its joints: a joint plane is no
// boundary, the next cell's walls take over (up to kJointDepth cells on, which
// covers kDistanceCap_m for cells of 1 m and more).
double World::cell_distance(std::size_t k, const Eigen::Vector3d& point, int direction,
                            int depth) const {
  const Cell& cell = cells_[k];
  const Eigen::Vector2d p = point.head<2>();
  const double y = (p - cell.origin_xy).dot(detail::perpendicular(cell.axis_xy));
  double d = detail::section_inside_distance(shapes_[k], y, point.z(), true);
  for (const int side : {-1, 1}) {
    if (direction != 0 && side != direction) continue;
    const bool at_end = side > 0;
    double plane = at_end ? cell.end_normal_xy.dot(p - cell.end_point_xy)
                          : cell.start_normal_xy.dot(p - cell.start_point_xy);
    const int next = at_end ? cell.end_neighbour : cell.start_neighbour;
    if (next >= 0 && depth > 0) {
      plane =
          std::max(plane, cell_distance(static_cast<std::size_t>(next), point, side, depth - 1));
    }
    d = std::min(d, plane);
  }
  return d;
}

double World::roadway_distance(const Eigen::Vector3d& point, const CellRange& range) const {
  double d = -kDistanceCap_m;
  for (const int i : range.cells) {
    d = std::max(d, cell_distance(static_cast<std::size_t>(i), point, 0, kJointDepth));
  }
  return std::min(d, kDistanceCap_m);
}

double World::solid_distance(const Eigen::Vector3d& point, const CellRange& range) const {
  double d = kDistanceCap_m;
  for (const int i : range.obstacles) {
    d = std::min(d, obstacle_distance(obstacles_[static_cast<std::size_t>(i)], point));
  }
  for (const int i : range.cells) {
    const auto k = static_cast<std::size_t>(i);
    d = std::min(d, detail::rib_distance(cells_[k], shapes_[k], inner_shapes_[k], ribs_, point));
  }
  return d;
}

double World::distance(const Eigen::Vector3d& point) const {
  const CellRange* range = grid_at(point);
  if (!range) return -kDistanceCap_m;
  const double road = roadway_distance(point, *range);
  if (road <= 0.0) return road;
  return std::max(-kDistanceCap_m, std::min(road, solid_distance(point, *range)));
}

VoxelState World::classify(const Eigen::Vector3d& center, double half_extent_m) const {
  const CellRange* range = grid_at(center);
  if (!range) return VoxelState::kOutside;
  const double road = roadway_distance(center, *range);
  if (road < -half_extent_m) return VoxelState::kOutside;
  if (road <= half_extent_m) return VoxelState::kOccupied;
  return solid_distance(center, *range) > half_extent_m ? VoxelState::kFree : VoxelState::kOccupied;
}

std::optional<double> World::floor_height(const Eigen::Vector2d& xy) const {
  const Eigen::Vector3d probe(xy.x(), xy.y(), kFloorProbe_m);
  const std::vector<int> start = cells_containing(probe);
  if (start.empty() || distance(probe) <= 0.0) return std::nullopt;
  const Eigen::Vector3d down(0.0, 0.0, -1.0);
  Hit hit = cast_roadway(probe, down, start);
  if (!hit.valid()) return std::nullopt;
  for (const int i : obstacles_near(probe, kFloorProbe_m + 0.01)) {
    cast_obstacle(i, probe, down, hit);
  }
  return kFloorProbe_m - hit.t;
}

}  // namespace minemap::sim
