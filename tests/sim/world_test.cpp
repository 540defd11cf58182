// Ray casting and the distance query against hand-computed roadways, and the
// consistency of both on generated ones.

#include "minemap/sim/world.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "minemap/core/error.hpp"
#include "minemap/sim/random.hpp"
#include "minemap/sim/rig.hpp"
#include "minemap/sim/roadway.hpp"

namespace minemap::sim {
namespace {

// One straight cell from x = 0 to x = 20 along +x, closed at both ends.
Cell straight_cell(const CrossSection& section) {
  Cell cell;
  cell.section = section;
  cell.start_point_xy = {0.0, 0.0};
  cell.end_point_xy = {20.0, 0.0};
  return cell;
}

World single_cell_world(const CrossSection& section, double rib_spacing = 0.0) {
  Cell cell = straight_cell(section);
  if (rib_spacing > 0.0) {
    cell.rib_spacing_m = rib_spacing;
    cell.rib_first_m = 1.0;
    cell.rib_last_m = 19.0;
  }
  return World({cell}, {}, {}, RibProfile{});
}

TEST(SimWorld, RectangularSectionDepthsAreAnalytic) {
  const World world = single_cell_world({4.0, 3.0, 3.0});
  const Eigen::Vector3d o(2.0, 0.5, 1.5);
  EXPECT_NEAR(world.cast(o, Eigen::Vector3d::UnitX()).t, 18.0, 1e-12);
  EXPECT_NEAR(world.cast(o, -Eigen::Vector3d::UnitX()).t, 2.0, 1e-12);
  EXPECT_NEAR(world.cast(o, Eigen::Vector3d::UnitY()).t, 1.5, 1e-12);
  EXPECT_NEAR(world.cast(o, -Eigen::Vector3d::UnitY()).t, 2.5, 1e-12);
  const Hit floor = world.cast(o, -Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(floor.t, 1.5, 1e-12);
  EXPECT_EQ(floor.material, Material::kFloor);
  EXPECT_NEAR(floor.normal.z(), 1.0, 1e-12);
  const Eigen::Vector3d diagonal = Eigen::Vector3d(1.0, 0.0, 1.0).normalized();
  EXPECT_NEAR(world.cast(o, diagonal).t, 1.5 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(world.distance(o), 1.5, 1e-12);
  EXPECT_NEAR(world.distance(Eigen::Vector3d(2.0, 0.0, 3.2)), -0.2, 1e-12);
}

TEST(SimWorld, ArchedSectionDepthsAreAnalytic) {
  // Width 4, crown 3.5, springing 2.5: circle radius 2.5 centred at z = 1.
  const World world = single_cell_world({4.0, 3.5, 2.5});
  EXPECT_NEAR(world.cast({5.0, 0.0, 1.5}, Eigen::Vector3d::UnitZ()).t, 2.0, 1e-12);
  const Hit off_centre = world.cast({5.0, 1.0, 1.5}, Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(off_centre.t, 1.0 + std::sqrt(2.5 * 2.5 - 1.0) - 1.5, 1e-12);
  EXPECT_NEAR(off_centre.normal.dot(Eigen::Vector3d(0.0, -1.0, -std::sqrt(5.25)).normalized()), 1.0,
              1e-12);
  EXPECT_NEAR(world.cast({5.0, 0.0, 2.0}, Eigen::Vector3d::UnitY()).t, 2.0, 1e-12);
  EXPECT_NEAR(world.distance({5.0, 0.0, 3.0}), 0.5, 1e-12);
  EXPECT_NEAR(world.distance({5.0, 0.0, 3.6}), -0.1, 1e-12);
}

TEST(SimWorld, RibsAreHitOnTheirInnerAndSideFaces) {
  const World world = single_cell_world({4.0, 3.0, 3.0}, 1.0);
  const double depth = RibProfile{}.depth_m, half = 0.5 * RibProfile{}.thickness_m;
  // Straight up at a rib and between two ribs.
  const Hit rib = world.cast({3.0, 0.0, 1.5}, Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(rib.t, 1.5 - depth, 1e-12);
  EXPECT_EQ(rib.material, Material::kSteel);
  EXPECT_NEAR(world.cast({3.5, 0.0, 1.5}, Eigen::Vector3d::UnitZ()).t, 1.5, 1e-12);
  // Close to the roof along +x from between the ribs: the next rib's side face.
  const Hit side = world.cast({3.5, 0.0, 2.95}, Eigen::Vector3d::UnitX());
  EXPECT_NEAR(side.t, 0.5 - half, 1e-12);
  EXPECT_NEAR(side.normal.x(), -1.0, 1e-12);
  EXPECT_NEAR(world.distance({3.0, 0.0, 2.8}), 3.0 - depth - 2.8, 1e-12);
  EXPECT_LT(world.distance({3.0, 0.0, 2.95}), 0.0);
}

TEST(SimWorld, ObstaclesAreHitAndMeasured) {
  std::vector<Obstacle> obstacles = {
      {Obstacle::Shape::kSphere, Material::kRockPile, {10.0, 0.0, 1.5}, {0.0, 0.0, 0.0}, 0.5, 0.0},
      {Obstacle::Shape::kCapsule, Material::kPipe, {6.0, -2.0, 1.5}, {6.0, 2.0, 1.5}, 0.1, 0.0},
      {Obstacle::Shape::kBox, Material::kEquipment, {14.0, 0.0, 1.0}, {0.5, 0.5, 1.0}, 0.3, 0.0}};
  const World world({straight_cell({4.0, 3.0, 3.0})}, obstacles, {}, RibProfile{});
  const Hit pipe = world.cast({2.0, 0.0, 1.5}, Eigen::Vector3d::UnitX());
  EXPECT_NEAR(pipe.t, 3.9, 1e-12);
  EXPECT_EQ(pipe.material, Material::kPipe);
  EXPECT_NEAR(world.cast({8.0, 0.0, 1.5}, Eigen::Vector3d::UnitX()).t, 1.5, 1e-12);
  EXPECT_NEAR(world.distance({8.0, 0.0, 1.5}), 1.5, 1e-12);
  EXPECT_NEAR(world.distance({10.0, 0.0, 1.5}), -0.5, 1e-12);
  const Hit box = world.cast({12.0, 0.0, 0.5}, Eigen::Vector3d::UnitX());
  EXPECT_EQ(box.material, Material::kEquipment);
  EXPECT_NEAR(world.distance(Eigen::Vector3d(12.0 + box.t, 0.0, 0.5)), 0.0, 1e-12);
}

// Every cast ray ends on the zero level of the distance query, and the ray's
// path before it lies in free space.
void expect_casts_match_distance(const Roadway& roadway, std::uint64_t seed) {
  RigMotionConfig motion;
  motion.seed = seed;
  const Trajectory trajectory = rig_trajectory(roadway.route_xy, roadway.closed_route, motion);
  int checked = 0;
  for (std::size_t i = 0; i < trajectory.size(); i += 37) {
    const Eigen::Vector3d o = trajectory[i].world_from_camera.translation();
    ASSERT_GT(roadway.world.distance(o), 0.0) << "pose " << i;
    for (std::uint64_t k = 0; k < 200; ++k) {
      const std::uint64_t h = hash_key(seed, i, k);
      const Eigen::Vector3d d =
          Eigen::Vector3d(gaussian_like(h), gaussian_like(mix64(h)), gaussian_like(mix64(h + 1)))
              .normalized();
      const Hit hit = roadway.world.cast(o, d);
      ASSERT_TRUE(hit.valid());
      const Eigen::Vector3d p = o + hit.t * d;
      ASSERT_NEAR(roadway.world.distance(p), 0.0, 1e-7) << "pose " << i << " ray " << k;
      ASSERT_GT(roadway.world.distance(o + 0.5 * hit.t * d), 0.0);
      ASSERT_GT(roadway.world.distance(p - 1e-4 * d), 0.0);
      ASSERT_GT(hit.normal.dot(-d), -1e-9);
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
}

TEST(SimWorld, GeneratedRoadwaysCastOntoTheirDistanceZeroLevel) {
  for (const SectionKind kind : {SectionKind::kRectangular, SectionKind::kArched}) {
    RoadwayConfig config;
    config.length_m = 150.0;
    config.section = kind;
    config.junction_spacing_m = 30.0;
    const Roadway roadway = generate_roadway(config);
    EXPECT_GT(roadway.summary.t_junctions + roadway.summary.cross_junctions, 0);
    EXPECT_GT(roadway.summary.curves, 0);
    EXPECT_GT(roadway.summary.obstacles, 0);
    expect_casts_match_distance(roadway, 3);
  }
  RoadwayConfig loop;
  loop.layout = LayoutKind::kLoop;
  loop.length_m = 40.0;
  expect_casts_match_distance(generate_roadway(loop), 4);
  RoadwayConfig course;
  course.feasibility_course = true;
  course.length_m = 55.0;
  for (const std::uint64_t seed : {1, 2}) {
    course.seed = seed;
    expect_casts_match_distance(generate_roadway(course), 5 + seed);
  }
}

TEST(SimWorld, DistanceIsNotCutShortAtJointsBetweenCells) {
  RoadwayConfig config;
  config.length_m = 120.0;
  config.furniture = false;
  config.curve_fraction = 0.6;
  const Roadway roadway = generate_roadway(config);
  ASSERT_GT(roadway.summary.curves, 0);
  // On the centre line at 1.5 m the nearest surface is the floor or a rib.
  for (std::size_t i = 0; i + 1 < roadway.route_xy.size(); ++i) {
    for (double f = 0.0; f < 1.0; f += 0.05) {
      const Eigen::Vector2d xy =
          roadway.route_xy[i] + f * (roadway.route_xy[i + 1] - roadway.route_xy[i]);
      if ((xy - roadway.route_xy.front()).norm() < 2.0 ||
          (xy - roadway.route_xy.back()).norm() < 2.0) {
        continue;  // the dead ends
      }
      ASSERT_GT(roadway.world.distance({xy.x(), xy.y(), 1.5}), 1.45) << i << " " << f;
      ASSERT_EQ(roadway.world.classify({xy.x(), xy.y(), 1.5}, 0.5), VoxelState::kFree);
    }
  }
}

TEST(SimWorld, GenerationIsDeterministicAndScales) {
  RoadwayConfig config;
  config.length_m = 2000.0;
  const Roadway a = generate_roadway(config), b = generate_roadway(config);
  ASSERT_EQ(a.world.cells().size(), b.world.cells().size());
  for (std::size_t i = 0; i < a.world.cells().size(); ++i) {
    EXPECT_EQ(a.world.cells()[i].origin_xy, b.world.cells()[i].origin_xy);
  }
  double length = 0.0;
  for (std::size_t i = 0; i + 1 < a.route_xy.size(); ++i) {
    length += (a.route_xy[i + 1] - a.route_xy[i]).norm();
  }
  EXPECT_NEAR(length, 2000.0, 5.0);
  config.seed = 8;
  EXPECT_GT((generate_roadway(config).route_xy.back() - a.route_xy.back()).norm(), 1.0);
}

TEST(SimRig, OutAndBackReturnsFacingTheOtherWay) {
  RoadwayConfig config;
  config.length_m = 30.0;
  const Roadway roadway = generate_roadway(config);
  RigMotionConfig motion;
  motion.out_and_back = true;
  motion.mount = RigMount::kHandheld;
  const Trajectory gt = rig_trajectory(roadway.route_xy, false, motion);
  const double drive_s = (30.0 - 1.5 - 6.0) / motion.speed_mps;  // it turns 6 m before the end
  EXPECT_NEAR(gt.back().timestamp_s, 2.0 * drive_s + std::numbers::pi / 0.6, 0.05);
  const Rigid3d& first = gt.front().world_from_camera;
  const Rigid3d& last = gt.back().world_from_camera;
  EXPECT_LT((first.translation() - last.translation()).head<2>().norm(), 0.3);
  // Both look along the roadway's axis, in opposite directions.
  EXPECT_LT(first.rotation_matrix().col(2).dot(last.rotation_matrix().col(2)), -0.9);
  for (std::size_t i = 1; i < gt.size(); ++i) {
    ASSERT_LT(
        (gt[i].world_from_camera.translation() - gt[i - 1].world_from_camera.translation()).norm(),
        0.1);
    ASSERT_GT(roadway.world.distance(gt[i].world_from_camera.translation()), 0.3);
  }
}

TEST(SimRig, LoopReturnsToItsStart) {
  RoadwayConfig config;
  config.layout = LayoutKind::kLoop;
  config.length_m = 30.0;
  const Roadway roadway = generate_roadway(config);
  ASSERT_TRUE(roadway.closed_route);
  const Trajectory gt = rig_trajectory(roadway.route_xy, true, RigMotionConfig{});
  EXPECT_NEAR(gt.back().timestamp_s * 1.5, 2.0 * (30.0 + 24.0), 0.1);
  EXPECT_LT((gt.front().world_from_camera.translation() - gt.back().world_from_camera.translation())
                .head<2>()
                .norm(),
            0.3);
  for (const StampedPose& p : gt) {
    ASSERT_GT(roadway.world.distance(p.world_from_camera.translation()), 0.3);
  }
}

TEST(SimWorld, BadConfigurationsAreRejected) {
  RoadwayConfig config;
  config.length_m = -5.0;
  EXPECT_THROW((void)generate_roadway(config), InputError);
  config.length_m = 50.0;
  config.width_m = 1.0;
  EXPECT_THROW((void)generate_roadway(config), InputError);
  RigMotionConfig motion;
  motion.speed_mps = 0.0;
  EXPECT_THROW(motion.validate(), InputError);
}

}  // namespace
}  // namespace minemap::sim
