// The feasible domain on the simulator's feasibility course, mapped from rendered depth
// with the true poses, scored against the exact world: the answer depends on the vehicle,
// "feasible" is never wrong, and paths are collision-free.

#include "minemap/sim/course.hpp"

#include <gtest/gtest.h>

#include "minemap/io/vehicle_config.hpp"
#include "minemap/pipeline/feasible_stage.hpp"
#include "minemap/pipeline/sim_mapping.hpp"
#include "minemap/sim/rig.hpp"
#include "minemap/sim/roadway.hpp"

namespace minemap::feasible {
namespace {

struct Course {
  sim::Roadway roadway;
  occupancy::OccupancyMap map;
  TruthColumns truth;
};

Course make_course(double dust) {
  sim::RoadwayConfig config;
  config.feasibility_course = true;
  config.length_m = 55.0;
  Course out{sim::generate_roadway(config), occupancy::OccupancyMap(), {}};
  const Trajectory poses = sim::rig_trajectory(out.roadway.route_xy, false, {});
  pipeline::SimMappingConfig mapping;
  mapping.every = 3;
  mapping.render.dust_density = dust;
  mapping.filter_depth = dust > 0.0;
  out.map = pipeline::map_simulated_route(out.roadway.world, poses, mapping);
  const Eigen::Vector2d pad = Eigen::Vector2d::Constant(1.0);
  const Eigen::AlignedBox2d box(out.roadway.world.bounds_min().head<2>() - pad,
                                out.roadway.world.bounds_max().head<2>() + pad);
  out.truth = sample_truth_columns(pipeline::probe_of(out.roadway.world), box, 0.7);
  return out;
}

const Course& course() {
  static const Course c = make_course(0.0);
  return c;
}

io::VehicleConfig vehicle(const std::string& name) {
  return io::read_vehicle_config("config/vehicles/" + name + ".yaml");
}

const sim::CourseFeature& feature(sim::CourseFeatureKind kind) {
  for (const sim::CourseFeature& f : course().roadway.features) {
    if (f.kind == kind) return f;
  }
  throw std::runtime_error("no such course feature");
}

bool fits_any_heading(const FeasibleDomain& d, double x, double y) {
  for (int k = 0; k < 32; ++k) {
    if (d.checker().fits({x, y, 2 * M_PI * k / 32})) return true;
  }
  return false;
}

TEST(FeasibleCourse, NothingTheMapCallsFeasibleHitsTheWorld) {
  for (const std::string name : {"inspection-robot", "shuttle-car", "roof-bolter"}) {
    const FeasibleDomain d(course().map, vehicle(name));
    const FeasibleScore s = score_feasible(d, course().truth, 2);
    std::printf("%s: %zu map-feasible poses, false feasible %zu, recall %.3f of %zu\n",
                name.c_str(), s.map_feasible, s.false_feasible, s.recall(), s.truth_feasible);
    EXPECT_EQ(s.false_feasible, 0u) << name;
    for (const FalseFeasiblePose& e : s.false_feasible_examples) {
      ADD_FAILURE() << name << " fits at (" << e.pose.x << ", " << e.pose.y << ", "
                    << e.pose.heading_rad * 180 / M_PI << " deg), the world says: " << e.reason;
    }
    if (name == "inspection-robot") {
      EXPECT_GT(s.map_feasible, 10000u);
      EXPECT_GT(s.recall(), 0.8);  // 0.816 measured
    }
  }
}

TEST(FeasibleCourse, InDustFalseFeasibleStaysBelowATenthOfAPercent) {
  const Course dusty = make_course(0.3);
  for (const std::string name : {"inspection-robot", "shuttle-car"}) {
    const FeasibleDomain d(dusty.map, vehicle(name));
    const FeasibleScore s = score_feasible(d, dusty.truth, 2);
    std::printf("dust 0.3, %s: %zu map-feasible poses, false feasible %zu (%.4f %%), recall %.3f\n",
                name.c_str(), s.map_feasible, s.false_feasible, 100.0 * s.false_feasible_rate(),
                s.recall());
    EXPECT_LE(s.false_feasible_rate(), 0.001) << name;
  }
}

TEST(FeasibleCourse, TheNarrowSectionPassesTheInspectionRobotAndStopsTheShuttleCar) {
  const sim::CourseFeature& narrow = feature(sim::CourseFeatureKind::kNarrowSection);
  const FeasibleDomain robot(course().map, vehicle("inspection-robot"));
  const FeasibleDomain car(course().map, vehicle("shuttle-car"));
  EXPECT_TRUE(robot.checker().fits({narrow.center.x(), narrow.center.y(), 0.0}));
  EXPECT_FALSE(fits_any_heading(car, narrow.center.x(), narrow.center.y()));
  // Past the section, the car's reachable region never comes back through it.
  const Pose2 after{narrow.center.x() + 8.5, 0.0, M_PI};
  ASSERT_TRUE(car.checker().fits(after)) << describe_misfit(car.checker(), after);
  const ReachableRegion region = reachable_region(car.checker(), after);
  EXPECT_GT(region.reachable_cells, 50u);
  const FloorGrid& g = car.floor();
  for (int iy = 0; iy < g.ny; ++iy) {
    for (int ix = 0; ix < g.nx; ++ix) {
      if (!region.cells[static_cast<std::size_t>(iy) * g.nx + ix]) continue;
      const Eigen::Vector2d c = g.center(ix, iy);
      ASSERT_FALSE(std::abs(c.y()) < 3.0 && c.x() < narrow.center.x()) << c.transpose();
    }
  }
}

TEST(FeasibleCourse, LowRoofAndOverheadObstaclesStopTheTallVehicleOnly) {
  const FeasibleDomain robot(course().map, vehicle("inspection-robot"));
  const FeasibleDomain bolter(course().map, vehicle("roof-bolter"));
  for (const auto kind : {sim::CourseFeatureKind::kLowRoof, sim::CourseFeatureKind::kCrossPipe,
                          sim::CourseFeatureKind::kHangingCable}) {
    const sim::CourseFeature& f = feature(kind);
    SCOPED_TRACE(sim::course_feature_name(kind));
    EXPECT_TRUE(robot.checker().fits({f.center.x(), f.center.y(), 0.0}))
        << describe_misfit(robot.checker(), {f.center.x(), f.center.y(), 0.0});
    EXPECT_FALSE(fits_any_heading(bolter, f.center.x(), f.center.y()));
  }
}

TEST(FeasibleCourse, PathsAreCollisionFreeAndNoPathEntersTheBlockedBranch) {
  const io::VehicleConfig v = vehicle("inspection-robot");
  const FeasibleDomain d(course().map, v);
  const sim::CourseFeature& roof = feature(sim::CourseFeatureKind::kLowRoof);
  const Pose2 start{6.0, 0.0, 0.0}, goal{roof.center.x() + 4.0, 0.0, 0.0};
  const PlanResult plan = plan_path(d.checker(), start, goal);
  ASSERT_EQ(plan.status, PlanStatus::kFound) << plan.reason;
  EXPECT_EQ(poses_in_collision(course().truth, v, plan.path), 0u);
  // Against the same planner on the world's exact occupancy.
  const FeasibleDomain ideal(pipeline::truth_map(course().roadway.world, 0.05), v, {{}, 1});
  const PlanResult best = plan_path(ideal.checker(), start, goal);
  ASSERT_EQ(best.status, PlanStatus::kFound) << best.reason;
  std::printf("path %.2f m, on the exact world %.2f m (ratio %.4f), %zu expansions, %.3f s\n",
              plan.length_m, best.length_m, plan.length_m / best.length_m, plan.expansions,
              plan.seconds);
  EXPECT_LE(plan.length_m, 1.05 * best.length_m);
  // Behind the rock pile: never a path.
  const sim::CourseFeature& pocket = feature(sim::CourseFeatureKind::kDeadEnd);
  const PlanResult none = plan_path(d.checker(), goal, {pocket.center.x(), pocket.center.y(), 0.0});
  EXPECT_NE(none.status, PlanStatus::kFound);
  EXPECT_FALSE(none.reason.empty());
}

}  // namespace
}  // namespace minemap::feasible
