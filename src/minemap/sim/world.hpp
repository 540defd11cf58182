#pragma once
// The simulated world: a roadway network as a union of convex cells (straight
// pieces of a rectangular or arched cross-section between two vertical planes,
// with steel support ribs) and solid obstacles inside it. Ray casting and the
// signed distance query are closed-form on the same geometry, so depth rendered
// from it lies exactly on the surface the distance query describes.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <unordered_map>
#include <vector>

namespace minemap::sim {

namespace detail {
// The parameters of a section (or of its rib-shrunk inner copy) ready for ray casting.
struct SectionShape {
  double half_width = 0.0;
  double height = 0.0;
  bool arched = false;
  double arch_center_z = 0.0;  // the arch circle's centre (y = 0)
  double arch_radius = 0.0;
  double springing_z = 0.0;  // where the arch meets the walls
};
// A cell's rib count and 1 / spacing, computed once per cell for the ray casts.
struct RibLayout {
  int count = 0;
  double inv_spacing = 0.0;
};
}  // namespace detail

enum class Material : std::uint8_t {
  kRock,
  kCoal,
  kFloor,
  kSteel,
  kPipe,
  kCable,
  kEquipment,
  kRockPile
};

// Cross-section of a roadway, floor at z = 0. Rectangular when wall_height_m
// equals height_m, else a circular arch springs from wall_height_m to the crown.
struct CrossSection {
  double width_m = 4.5;
  double height_m = 3.6;
  double wall_height_m = 3.6;
  [[nodiscard]] bool arched() const { return wall_height_m < height_m - 1e-9; }
};

// Steel support ribs (arch sets or rectangular frames) lining the section.
struct RibProfile {
  double thickness_m = 0.12;  // along the roadway
  double depth_m = 0.12;      // from the wall inwards
};

// A straight piece of roadway. Local frame: x along axis_xy, y to its left, z up.
struct Cell {
  Eigen::Vector2d origin_xy = Eigen::Vector2d::Zero();  // centre line at local x = 0
  Eigen::Vector2d axis_xy = Eigen::Vector2d::UnitX();   // unit
  // Bounding vertical planes through a point, normals (unit, xy) pointing inside.
  Eigen::Vector2d start_point_xy = Eigen::Vector2d::Zero();
  Eigen::Vector2d start_normal_xy = Eigen::Vector2d::UnitX();
  Eigen::Vector2d end_point_xy = Eigen::Vector2d::UnitX();
  Eigen::Vector2d end_normal_xy = -Eigen::Vector2d::UnitX();
  CrossSection section;
  // The cells continuing the roadway through the start and end planes (-1: a wall).
  int start_neighbour = -1;
  int end_neighbour = -1;
  // Ribs at rib_first_m + k * rib_spacing_m <= rib_last_m (local x); none if spacing <= 0.
  double rib_spacing_m = 0.0;
  double rib_first_m = 0.0;
  double rib_last_m = -1.0;
};

// kRamp: a box whose two ends along its local x slope, a trapezoid in (x, z)
// extruded along y. The bottom spans |x| <= b.x, the flat top |x| <= top_half_length_m;
// with top_half_length_m = b.x it is a box.
struct Obstacle {
  enum class Shape : std::uint8_t { kBox, kCapsule, kSphere, kRamp };
  Shape shape = Shape::kSphere;
  Material material = Material::kRockPile;
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  // box / ramp centre, capsule end, sphere centre
  Eigen::Vector3d b = Eigen::Vector3d::Zero();  // box / ramp half extents, capsule other end
  double radius_m = 0.0;                        // capsule and sphere
  double yaw_rad = 0.0;                         // box and ramp rotation about z
  double top_half_length_m = 0.0;               // ramp
};

// A lamp on the roof (the `lit` lighting preset).
struct Lamp {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
};

struct Hit {
  double t = std::numeric_limits<double>::infinity();  // along the unit ray
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();    // unit, facing the free space
  Material material = Material::kRock;
  [[nodiscard]] bool valid() const { return t < std::numeric_limits<double>::infinity(); }
};

enum class VoxelState : std::uint8_t { kOutside = 0, kFree = 1, kOccupied = 2 };

class World {
 public:
  World() = default;
  World(std::vector<Cell> cells, std::vector<Obstacle> obstacles, std::vector<Lamp> lamps,
        RibProfile ribs);

  [[nodiscard]] const std::vector<Cell>& cells() const { return cells_; }
  [[nodiscard]] const std::vector<Obstacle>& obstacles() const { return obstacles_; }
  [[nodiscard]] const std::vector<Lamp>& lamps() const { return lamps_; }
  [[nodiscard]] const RibProfile& ribs() const { return ribs_; }
  [[nodiscard]] Eigen::Vector3d bounds_min() const { return bounds_min_; }
  [[nodiscard]] Eigen::Vector3d bounds_max() const { return bounds_max_; }

  // Cells whose interior contains the point (ray casts start in one of them).
  [[nodiscard]] std::vector<int> cells_containing(const Eigen::Vector3d& point) const;
  // Obstacles whose bounding box comes within range_m of the point.
  [[nodiscard]] std::vector<int> obstacles_near(const Eigen::Vector3d& point, double range_m) const;

  // First exit of the unit ray from the roadway (walls, floor, roof, ribs), the
  // ray starting inside one of start_cells; invalid if it starts outside.
  [[nodiscard]] Hit cast_roadway(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                 std::span<const int> start_cells) const;
  // The obstacle's first hit along the unit ray if nearer than hit.t.
  void cast_obstacle(int index, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                     Hit& hit) const;
  // A full cast: roadway and every obstacle (slow path for tests and tools).
  [[nodiscard]] Hit cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const;

  // Signed distance to the nearest surface, positive in free space, negative in
  // rock or inside an obstacle. Exact on the surface (zero there) and in open
  // space; near edges and corners a lower bound of the true magnitude.
  // Magnitudes are capped at kDistanceCap_m.
  [[nodiscard]] double distance(const Eigen::Vector3d& point) const;
  // Free (farther than half_extent_m from any surface), occupied (a surface or
  // an obstacle within), or outside (in the rock beyond the roadway).
  [[nodiscard]] VoxelState classify(const Eigen::Vector3d& center, double half_extent_m) const;

  // Height of the walkable surface under xy: the first surface straight below the
  // probe point kFloorProbe_m above the roadway floor (z = 0), i.e. the floor or the
  // top of a ramp, step, rail or low rock pile. Nothing when xy is outside the
  // roadway or the probe point is inside a solid (equipment, a rib, the course's
  // rock pile): no vehicle stands there.
  [[nodiscard]] std::optional<double> floor_height(const Eigen::Vector2d& xy) const;

  static constexpr double kDistanceCap_m = 2.0;
  // Above every walkable surface (ramps 0.4 m, steps 0.25 m, rock piles 0.5 m) and
  // below every overhead obstacle (hanging cables end at 1 m, the course's low roof 1.9 m).
  static constexpr double kFloorProbe_m = 0.9;

 private:
  struct CellRange {
    std::vector<int> cells;
    std::vector<int> obstacles;
  };
  void build_index();
  [[nodiscard]] std::int64_t grid_key(int ix, int iy) const;
  [[nodiscard]] const CellRange* grid_at(const Eigen::Vector3d& point) const;
  static constexpr int kJointDepth = 4;
  // direction 0: both ends; -1 / +1: only through the start / end plane.
  [[nodiscard]] double cell_distance(std::size_t cell, const Eigen::Vector3d& point, int direction,
                                     int depth) const;
  [[nodiscard]] double roadway_distance(const Eigen::Vector3d& point, const CellRange& range) const;
  [[nodiscard]] double solid_distance(const Eigen::Vector3d& point, const CellRange& range) const;

  std::vector<Cell> cells_;
  std::vector<Obstacle> obstacles_;
  std::vector<Lamp> lamps_;
  RibProfile ribs_;
  std::vector<std::vector<int>> neighbours_;
  std::vector<detail::SectionShape> shapes_;        // per cell
  std::vector<detail::SectionShape> inner_shapes_;  // per cell, shrunk by the rib depth
  std::vector<detail::RibLayout> rib_layouts_;      // per cell
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> obstacle_boxes_;
  std::vector<Eigen::Vector2d> obstacle_yaw_;  // (cos, sin) of each obstacle's yaw
  std::unordered_map<std::int64_t, CellRange> grid_;
  double grid_size_m_ = 8.0;
  Eigen::Vector3d bounds_min_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d bounds_max_ = Eigen::Vector3d::Zero();
};

// Axis-aligned bounds of an obstacle.
[[nodiscard]] std::pair<Eigen::Vector3d, Eigen::Vector3d> obstacle_bounds(const Obstacle& o);
// Signed distance to an obstacle's surface (negative inside).
[[nodiscard]] double obstacle_distance(const Obstacle& o, const Eigen::Vector3d& point);

}  // namespace minemap::sim
