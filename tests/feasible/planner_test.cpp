// Paths and the reachable region on the analytic corridor.

#include "minemap/feasible/planner.hpp"

#include <gtest/gtest.h>

#include "feasible/scene.hpp"
#include "minemap/feasible/domain.hpp"

namespace minemap::feasible {
namespace {

TEST(Planner, FindsACollisionFreePathThroughTheNarrowSection) {
  const FeasibleDomain d(test::corridor(), test::small_vehicle());
  const PlanResult plan = plan_path(d.checker(), {1.0, 0.5, 0.0}, {7.0, -0.5, 0.0});
  ASSERT_EQ(plan.status, PlanStatus::kFound) << plan.reason;
  EXPECT_GE(plan.length_m, std::hypot(6.0, 1.0) - 0.2);
  EXPECT_LE(plan.length_m, 6.0 * 1.15);
  EXPECT_GT(plan.min_clearance_m, 0.0);
  for (std::size_t i = 0; i < plan.path.size(); ++i) {
    const PathPose& p = plan.path[i];
    ASSERT_TRUE(d.checker().fits({p.x, p.y, p.heading_rad})) << i;
    if (i > 0) {
      EXPECT_LE(std::hypot(p.x - plan.path[i - 1].x, p.y - plan.path[i - 1].y), 0.25);
    }
  }
  EXPECT_NEAR(plan.path.back().x, 7.0, 1e-9);
}

TEST(Planner, ReportsNoPathWhenTheVehicleDoesNotFitThrough) {
  const FeasibleDomain d(test::corridor(), test::wide_vehicle());
  const PlanResult plan = plan_path(d.checker(), {2.0, 0.0, 0.0}, {7.9, 0.0, 0.0});
  EXPECT_EQ(plan.status, PlanStatus::kNoPath);
  EXPECT_NE(plan.reason.find("not connected"), std::string::npos) << plan.reason;
  EXPECT_TRUE(plan.path.empty());
}

TEST(Planner, NamesAnInfeasibleStartOrGoal) {
  const FeasibleDomain d(test::corridor(), test::small_vehicle());
  const PlanResult in_rock = plan_path(d.checker(), {1.0, 0.0, 0.0}, {5.0, 1.6, 0.0});
  EXPECT_EQ(in_rock.status, PlanStatus::kGoalInfeasible);
  EXPECT_NE(in_rock.reason.find("rock"), std::string::npos) << in_rock.reason;
  const PlanResult on_step = plan_path(d.checker(), {10.0, 0.0, 0.0}, {1.0, 0.0, 0.0});
  EXPECT_EQ(on_step.status, PlanStatus::kStartInfeasible) << on_step.reason;
}

TEST(Planner, TheStepSplitsTheReachableRegion) {
  const FeasibleDomain d(test::corridor(), test::small_vehicle());
  const ReachableRegion r = reachable_region(d.checker(), {1.0, 0.0, 0.0});
  const FloorGrid& g = d.floor();
  const auto reached = [&](double x, double y) {
    const Eigen::Vector2i c = g.cell_of({x, y});
    return r.cells[static_cast<std::size_t>(c.y()) * g.nx + c.x()] != 0;
  };
  EXPECT_TRUE(reached(1.0, 0.0));
  EXPECT_TRUE(reached(7.0, 0.0));
  EXPECT_TRUE(reached(9.2, 0.0));
  EXPECT_FALSE(reached(11.0, 0.0));  // above the 0.25 m step
  EXPECT_FALSE(reached(5.0, 1.5));
  // Every reachable cell is a feasible floor cell.
  for (std::size_t i = 0; i < r.cells.size(); ++i) {
    if (r.cells[i]) {
      ASSERT_EQ(g.cells[i].status, CellStatus::kFeasible) << i;
    }
  }
}

}  // namespace
}  // namespace minemap::feasible
