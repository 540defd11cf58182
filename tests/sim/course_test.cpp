// The feasibility course: every feature where its description says, solid inside
// and free around it, the floor heights of the ramp and the step, depth rendered
// onto the ramp's surface, the blocked branch, and a camera route that sees it all.

#include "minemap/sim/course.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <queue>

#include "minemap/core/error.hpp"
#include "minemap/sim/recording.hpp"
#include "minemap/sim/render.hpp"
#include "minemap/sim/rig.hpp"
#include "minemap/sim/roadway.hpp"
#include "support/test_data.hpp"

namespace minemap::sim {
namespace {

RoadwayConfig course_config(std::uint64_t seed) {
  RoadwayConfig config;
  config.seed = seed;
  config.length_m = 55.0;
  config.feasibility_course = true;
  return config;
}

// Seeds 1..4 give both sections and both turns (checked below).
constexpr std::array<std::uint64_t, 4> kSeeds = {1, 2, 3, 4};

const CourseFeature& feature(const Roadway& roadway, CourseFeatureKind kind) {
  for (const CourseFeature& f : roadway.features) {
    if (f.kind == kind) return f;
  }
  throw std::runtime_error("no such feature");
}

// A point given in the feature's frame (x along the roadway, from its centre).
Eigen::Vector3d at(const CourseFeature& f, double x, double y, double z) {
  const double c = std::cos(f.yaw_rad), s = std::sin(f.yaw_rad);
  return f.center + Eigen::Vector3d(c * x - s * y, s * x + c * y, z);
}
// A world point in the feature's frame.
Eigen::Vector3d local(const CourseFeature& f, const Eigen::Vector3d& p) {
  const double c = std::cos(f.yaw_rad), s = std::sin(f.yaw_rad);
  const Eigen::Vector3d q = p - f.center;
  return {c * q.x() + s * q.y(), -s * q.x() + c * q.y(), q.z()};
}
// The same at floor level, height z above the floor.
Eigen::Vector3d at_floor(const CourseFeature& f, double x, double y, double z) {
  return at(f, x, y, z - f.center.z());
}

TEST(SimCourse, HasEveryFeatureInBothSectionsAndBothTurns) {
  std::map<std::string, int> seen;
  for (const std::uint64_t seed : kSeeds) {
    const Roadway roadway = generate_roadway(course_config(seed));
    ASSERT_EQ(roadway.features.size(), 8u);
    const std::vector<CourseFeatureKind> kinds = {
        CourseFeatureKind::kCrossPipe,    CourseFeatureKind::kNarrowSection,
        CourseFeatureKind::kHangingCable, CourseFeatureKind::kLowRoof,
        CourseFeatureKind::kRockPile,     CourseFeatureKind::kDeadEnd,
        CourseFeatureKind::kRamp,         CourseFeatureKind::kStep};
    for (std::size_t i = 0; i < kinds.size(); ++i) EXPECT_EQ(roadway.features[i].kind, kinds[i]);
    ++seen[roadway.summary.section];
    ++seen[roadway.route_xy.back().y() > 0.0 ? "left" : "right"];
    EXPECT_EQ(roadway.summary.t_junctions, 1);
    EXPECT_NEAR(roadway.route_xy.back().x(), 30.0, 1e-12);
    for (const CourseFeature& f : roadway.features) {
      const bool off_route =
          f.kind == CourseFeatureKind::kRockPile || f.kind == CourseFeatureKind::kDeadEnd;
      EXPECT_EQ(f.on_route, !off_route) << course_feature_name(f.kind);
      for (const int i : f.obstacles) {
        ASSERT_GE(i, 0);
        ASSERT_LT(i, static_cast<int>(roadway.world.obstacles().size()));
        // Each solid reaches into the feature's box.
        const auto [lo, hi] = obstacle_bounds(roadway.world.obstacles()[static_cast<size_t>(i)]);
        const Eigen::Vector3d nearest = f.center.cwiseMax(lo).cwiseMin(hi);
        EXPECT_LT((nearest - f.center).norm(), f.half_extents.norm())
            << course_feature_name(f.kind);
      }
    }
  }
  EXPECT_GT(seen["rectangular"], 0);
  EXPECT_GT(seen["arched"], 0);
  EXPECT_GT(seen["left"], 0);
  EXPECT_GT(seen["right"], 0);
}

TEST(SimCourse, SolidInsideEachFeatureAndFreeAroundIt) {
  for (const std::uint64_t seed : kSeeds) {
    const Roadway roadway = generate_roadway(course_config(seed));
    const World& world = roadway.world;
    const auto d = [&world](const Eigen::Vector3d& p) { return world.distance(p); };
    for (const CourseFeature& f : roadway.features) {
      const bool free_box =
          f.kind == CourseFeatureKind::kNarrowSection || f.kind == CourseFeatureKind::kDeadEnd;
      if (free_box) {
        EXPECT_GT(d(f.center), 0.5) << course_feature_name(f.kind);
      } else {
        EXPECT_LT(d(f.center), 0.0) << course_feature_name(f.kind);
        EXPECT_FALSE(f.obstacles.empty());
      }
    }
    // Exact distances below the overhead features and above the floor ones.
    for (const CourseFeatureKind kind :
         {CourseFeatureKind::kCrossPipe, CourseFeatureKind::kHangingCable,
          CourseFeatureKind::kLowRoof}) {
      const CourseFeature& f = feature(roadway, kind);
      EXPECT_NEAR(d(at_floor(f, 0.0, 0.0, f.clearance_m - 0.3)), 0.3, 1e-9)
          << course_feature_name(kind);
      EXPECT_LT(d(at_floor(f, 0.0, 0.0, f.clearance_m + 0.005)), 0.0);
    }
    const CourseFeature& ramp = feature(roadway, CourseFeatureKind::kRamp);
    EXPECT_NEAR(d(at_floor(ramp, 0.0, 0.0, ramp.rise_m + 0.3)), 0.3, 1e-9);
    EXPECT_NEAR(d(at_floor(ramp, 3.0, 0.5, 0.5)), 0.3 / std::sqrt(1.01), 1e-9);
    EXPECT_LT(d(at_floor(ramp, -3.0, -0.5, 0.19)), 0.0);
    EXPECT_GT(d(at_floor(ramp, -5.5, 0.0, 0.3)), 0.0);
    const CourseFeature& step = feature(roadway, CourseFeatureKind::kStep);
    EXPECT_NEAR(d(at_floor(step, 0.0, 0.0, 0.55)), 0.3, 1e-9);
    EXPECT_NEAR(d(at_floor(step, -1.3, 0.0, 0.6)), std::hypot(0.3, 0.35), 1e-9);
    EXPECT_LT(d(at_floor(step, 0.9, 0.0, 0.2)), 0.0);
    const CourseFeature& narrow = feature(roadway, CourseFeatureKind::kNarrowSection);
    EXPECT_NEAR(narrow.clear_width_m, 2.2, 1e-12);
    for (const double x : {-1.9, 0.0, 1.9}) {
      for (const double z : {0.3, 1.0, 1.4}) {
        for (const double side : {-1.0, 1.0}) {
          EXPECT_LT(d(at_floor(narrow, x, side * 1.11, z)), 0.0);
          EXPECT_NEAR(d(at_floor(narrow, x, side * 0.8, z)), std::min(0.3, z), 1e-9);
        }
      }
    }
    const CourseFeature& pile = feature(roadway, CourseFeatureKind::kRockPile);
    EXPECT_GT(d(at_floor(pile, -1.9, 0.0, 1.5)), 0.3);
  }
}

// The ramp: up at 10 % over 4 m, 2 m flat at 0.4 m, down again; the step 0.25 m over 2 m.
double ramp_height(double x) {
  const double a = std::abs(x);
  return a <= 1.0 ? 0.4 : a >= 5.0 ? 0.0 : 0.4 - 0.1 * (a - 1.0);
}

TEST(SimCourse, FloorHeightIsTheDesignedSurface) {
  for (const std::uint64_t seed : kSeeds) {
    const Roadway roadway = generate_roadway(course_config(seed));
    const World& world = roadway.world;
    const CourseFeature& ramp = feature(roadway, CourseFeatureKind::kRamp);
    EXPECT_NEAR(ramp.rise_m, 0.4, 1e-12);
    EXPECT_NEAR(ramp.slope_length_m, 4.0, 1e-12);
    EXPECT_NEAR(ramp.top_length_m, 2.0, 1e-12);
    for (double x = -6.47; x < 6.5; x += 0.1) {
      for (const double y : {-1.5, -0.4, 0.0, 0.7, 1.5}) {
        const std::optional<double> h = world.floor_height(at(ramp, x, y, 0.0).head<2>());
        ASSERT_TRUE(h.has_value()) << x << " " << y;
        EXPECT_NEAR(*h, ramp_height(x), 1e-6) << x << " " << y;
      }
    }
    const CourseFeature& step = feature(roadway, CourseFeatureKind::kStep);
    EXPECT_NEAR(step.rise_m, 0.25, 1e-12);
    for (double x = -1.97; x < 2.0; x += 0.1) {
      for (const double y : {-1.5, 0.0, 1.5}) {
        const std::optional<double> h = world.floor_height(at(step, x, y, 0.0).head<2>());
        ASSERT_TRUE(h.has_value());
        EXPECT_NEAR(*h, std::abs(x) < 1.0 ? 0.25 : 0.0, 1e-6) << x << " " << y;
      }
    }
    // Level floor under the low roof and the thin obstacles; nothing inside the
    // equipment, the rock pile or beyond the walls.
    for (const CourseFeatureKind kind : {CourseFeatureKind::kLowRoof, CourseFeatureKind::kCrossPipe,
                                         CourseFeatureKind::kHangingCable}) {
      const CourseFeature& f = feature(roadway, kind);
      const std::optional<double> h = world.floor_height(at(f, 0.0, 0.3, 0.0).head<2>());
      ASSERT_TRUE(h.has_value()) << course_feature_name(kind);
      EXPECT_NEAR(*h, 0.0, 1e-9);
    }
    const CourseFeature& narrow = feature(roadway, CourseFeatureKind::kNarrowSection);
    EXPECT_NEAR(*world.floor_height(at(narrow, 0.0, 0.0, 0.0).head<2>()), 0.0, 1e-9);
    EXPECT_FALSE(world.floor_height(at(narrow, 0.0, 1.5, 0.0).head<2>()).has_value());
    EXPECT_FALSE(world.floor_height(at(narrow, 0.0, -1.5, 0.0).head<2>()).has_value());
    const CourseFeature& pile = feature(roadway, CourseFeatureKind::kRockPile);
    EXPECT_FALSE(world.floor_height(at(pile, 0.0, 0.0, 0.0).head<2>()).has_value());
    EXPECT_FALSE(world.floor_height(Eigen::Vector2d(10.0, 3.0)).has_value());
  }
}

TEST(SimCourse, RenderedDepthOverTheRampLiesOnTheSurface) {
  const Roadway roadway = generate_roadway(course_config(7));
  const World& world = roadway.world;
  const CourseFeature& ramp = feature(roadway, CourseFeatureKind::kRamp);
  // 2 m before the toe, 1.5 m up, looking along the ramp pitched 20 degrees down.
  const Eigen::Vector3d position = at_floor(ramp, -7.0, 0.3, 1.5);
  const Eigen::Matrix3d world_from_body =
      (Eigen::AngleAxisd(ramp.yaw_rad, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(20.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  const Rigid3d pose(Eigen::Quaterniond(world_from_body * body_from_optical()), position);
  const Renderer renderer(oak_rgb_camera(), RenderConfig{});
  const RenderedFrame frame = renderer.render(world, pose, 0);
  const PinholeCamera& camera = renderer.camera();
  int on_ramp = 0, sensor_on_ramp = 0;
  double worst = 0.0;
  for (int v = 0; v < camera.height; v += 2) {
    for (int u = 0; u < camera.width; u += 2) {
      const float z = frame.ideal_depth_m.at<float>(v, u);
      if (z <= 0.0f) continue;
      const Eigen::Vector3d p = pose * Eigen::Vector3d((u - camera.cx) / camera.fx * z,
                                                       (v - camera.cy) / camera.fy * z, z);
      worst = std::max(worst, std::abs(world.distance(p)));
      const Eigen::Vector3d q = local(ramp, p);
      const bool over_ramp = p.z() > 0.005 && p.z() < 0.41 &&
                             std::abs(q.x()) < ramp.half_extents.x() && std::abs(q.y()) < 1.9;
      if (!over_ramp) continue;
      ++on_ramp;
      const std::optional<double> h = world.floor_height(p.head<2>());
      ASSERT_TRUE(h.has_value());
      EXPECT_NEAR(*h, p.z(), 1e-3) << u << "," << v;
      if (frame.depth_m.at<float>(v, u) > 0.0f) ++sensor_on_ramp;
    }
  }
  EXPECT_LT(worst, 1e-3);
  EXPECT_GT(on_ramp, 20000);
  EXPECT_GT(sensor_on_ramp, on_ramp * 9 / 10);  // the sensor sees it too
}

// Flood fill of the points with more than 0.3 m of clearance on a 0.1 m grid over
// the dead-end branch, from the junction: it reaches the pile but not past it.
TEST(SimCourse, RockPileBlocksTheBranch) {
  for (const std::uint64_t seed : kSeeds) {
    const Roadway roadway = generate_roadway(course_config(seed));
    const World& world = roadway.world;
    const CourseFeature& pile = feature(roadway, CourseFeatureKind::kRockPile);
    const CourseFeature& pocket = feature(roadway, CourseFeatureKind::kDeadEnd);
    // No point of the cross-sections through the pile is free (on the walls, 0).
    double best = -1.0;
    for (double y = -pile.half_extents.y() - 0.3; y <= pile.half_extents.y() + 0.3; y += 0.05) {
      for (double z = 0.01; z <= 2.0 * pile.half_extents.z() + 0.3; z += 0.05) {
        for (const double x : {-0.55, 0.0, 0.55}) {
          best = std::max(best, world.distance(at_floor(pile, x, y, z)));
        }
      }
    }
    EXPECT_LE(best, 1e-12) << "seed " << seed;
    const double step = 0.1, x0 = roadway.route_xy[1].x(), y0 = -3.0;
    const int nx =
        static_cast<int>((pocket.center.x() + pocket.half_extents.x() + 0.5 - x0) / step);
    const int ny = static_cast<int>(6.0 / step), nz = static_cast<int>(4.2 / step);
    auto point = [&](int i, int j, int k) {
      return Eigen::Vector3d(x0 + step * i, y0 + step * j, step * k);
    };
    std::vector<char> reached(static_cast<std::size_t>(nx * ny * nz), 0);
    auto index = [&](int i, int j, int k) {
      return static_cast<std::size_t>((k * ny + j) * nx + i);
    };
    std::queue<std::array<int, 3>> open;
    open.push({5, ny / 2, 15});
    ASSERT_GT(world.distance(point(5, ny / 2, 15)), 0.3);
    reached[index(5, ny / 2, 15)] = 1;
    double farthest = 0.0;
    while (!open.empty()) {
      const auto [i, j, k] = open.front();
      open.pop();
      farthest = std::max(farthest, point(i, j, k).x());
      for (const auto& [di, dj, dk] : std::array<std::array<int, 3>, 6>{
               {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}}}) {
        const int a = i + di, b = j + dj, c = k + dk;
        if (a < 0 || b < 0 || c < 0 || a >= nx || b >= ny || c >= nz) continue;
        if (reached[index(a, b, c)] || world.distance(point(a, b, c)) <= 0.3) continue;
        reached[index(a, b, c)] = 1;
        open.push({a, b, c});
      }
    }
    const double face = pile.center.x() - pile.half_extents.x();
    EXPECT_GT(farthest, face - 1.8) << "seed " << seed;  // up to the boulders
    EXPECT_LT(farthest, face) << "seed " << seed;
    EXPECT_GT(world.distance(pocket.center), 1.0);
  }
}

TEST(SimCourse, CameraRouteClearsAndSeesEveryFeature) {
  const Roadway roadway = generate_roadway(course_config(7));
  const World& world = roadway.world;
  for (const RigMount mount : {RigMount::kVehicle, RigMount::kHandheld}) {
    RigMotionConfig motion;
    motion.mount = mount;
    for (const StampedPose& pose : rig_trajectory(roadway.route_xy, false, motion)) {
      ASSERT_GT(world.distance(pose.world_from_camera.translation()), 0.25) << pose.timestamp_s;
    }
  }
  RigMotionConfig motion;
  const Trajectory trajectory = rig_trajectory(roadway.route_xy, false, motion);
  const PinholeCamera camera = oak_rgb_camera();
  std::map<std::size_t, int> hits;
  std::map<std::size_t, double> nearest;
  for (std::size_t i = 0; i < trajectory.size(); i += 15) {
    const Rigid3d& pose = trajectory[i].world_from_camera;
    for (int v = 2; v < camera.height; v += 4) {
      for (int u = 2; u < camera.width; u += 4) {
        const Eigen::Vector3d ray((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
        const Eigen::Vector3d d = pose.rotation_matrix() * ray.normalized();
        const Hit hit = world.cast(pose.translation(), d);
        if (!hit.valid() || hit.t / ray.norm() > 9.0) continue;  // beyond the sensor's range
        const Eigen::Vector3d p = pose.translation() + hit.t * d;
        for (std::size_t f = 0; f < roadway.features.size(); ++f) {
          for (const int o : roadway.features[f].obstacles) {
            if (std::abs(obstacle_distance(world.obstacles()[static_cast<std::size_t>(o)], p)) >
                1e-6) {
              continue;
            }
            ++hits[f];
            nearest[f] = nearest.count(f) ? std::min(nearest[f], hit.t) : hit.t;
          }
        }
      }
    }
  }
  for (std::size_t f = 0; f < roadway.features.size(); ++f) {
    if (roadway.features[f].obstacles.empty()) continue;
    const char* name = course_feature_name(roadway.features[f].kind);
    const bool thin = roadway.features[f].kind == CourseFeatureKind::kCrossPipe ||
                      roadway.features[f].kind == CourseFeatureKind::kHangingCable;
    EXPECT_GT(hits[f], thin ? 100 : 5000) << name;
    EXPECT_LT(nearest[f], 5.0) << name;
  }
}

TEST(SimCourse, SameSeedSameCourseAndMetadataListsIt) {
  const Roadway a = generate_roadway(course_config(5)), b = generate_roadway(course_config(5));
  ASSERT_EQ(a.world.obstacles().size(), b.world.obstacles().size());
  for (std::size_t i = 0; i < a.world.obstacles().size(); ++i) {
    EXPECT_EQ(a.world.obstacles()[i].a, b.world.obstacles()[i].a);
    EXPECT_EQ(a.world.obstacles()[i].radius_m, b.world.obstacles()[i].radius_m);
  }
  const std::filesystem::path dir = test::scratch_dir();
  RecordingConfig config;
  config.preset = "feasible";
  config.roadway = course_config(5);
  config.motion.max_frames = 2;
  (void)write_recording(dir, config);
  const nlohmann::json meta = nlohmann::json::parse(std::ifstream(dir / "metadata.json"));
  EXPECT_TRUE(meta["world"]["feasibility_course"].get<bool>());
  const nlohmann::json& features = meta["course"]["features"];
  ASSERT_EQ(features.size(), a.features.size());
  for (std::size_t i = 0; i < a.features.size(); ++i) {
    const CourseFeature& f = a.features[i];
    EXPECT_EQ(features[i]["kind"], course_feature_name(f.kind));
    for (int k = 0; k < 3; ++k) {
      EXPECT_DOUBLE_EQ(features[i]["center"][k].get<double>(), f.center[k]);
      EXPECT_DOUBLE_EQ(features[i]["half_extents"][k].get<double>(), f.half_extents[k]);
    }
    EXPECT_DOUBLE_EQ(features[i]["route_s_m"].get<double>(), f.route_s_m);
    EXPECT_EQ(features[i]["on_route"].get<bool>(), f.on_route);
  }
  EXPECT_DOUBLE_EQ(features[1]["clear_width_m"].get<double>(), 2.2);
  EXPECT_DOUBLE_EQ(features[3]["clearance_m"].get<double>(), 1.9);
  EXPECT_DOUBLE_EQ(features[7]["rise_m"].get<double>(), 0.25);
  EXPECT_EQ(meta["course"]["route_xy"].size(), 3u);
}

TEST(SimCourse, BadCourseConfigurationsAreRejected) {
  RoadwayConfig config = course_config(7);
  config.length_m = 40.0;
  EXPECT_THROW((void)generate_roadway(config), InputError);
  config = course_config(7);
  config.layout = LayoutKind::kLoop;
  EXPECT_THROW((void)generate_roadway(config), InputError);
  config = course_config(7);
  config.height_m = 2.8;
  EXPECT_THROW((void)generate_roadway(config), InputError);
  config = course_config(7);
  config.width_m = 3.2;
  EXPECT_THROW((void)generate_roadway(config), InputError);
}

// The ramp shape alone: casts end on its zero level, and the distance is exact
// (checked against the nearest of densely sampled surface points).
TEST(SimRamp, CastsAndDistanceAgree) {
  Cell cell;
  cell.section = {5.0, 3.5, 3.5};
  cell.start_point_xy = {0.0, 0.0};
  cell.end_point_xy = {20.0, 0.0};
  Obstacle ramp{
      Obstacle::Shape::kRamp, Material::kFloor, {10.0, 0.5, 0.3}, {3.0, 1.0, 0.3}, 0.0, 0.4, 1.0};
  const World world({cell}, {ramp}, {}, RibProfile{});
  std::vector<Eigen::Vector3d> surface;
  const double run = 2.0;
  for (double y = -1.0; y <= 1.0001; y += 0.02) {
    for (double s = 0.0; s <= 1.0001; s += 0.005) {
      surface.emplace_back(-3.0 + 6.0 * s, y, -0.3);
      surface.emplace_back(-1.0 + 2.0 * s, y, 0.3);
      for (const double sign : {-1.0, 1.0})
        surface.emplace_back(sign * (3.0 - run * s), y, -0.3 + 0.6 * s);
    }
  }
  for (double x = -3.0; x <= 3.0001; x += 0.02) {
    for (double z = -0.3; z <= 0.3001; z += 0.02) {
      const double half = 3.0 - (z + 0.3) / 0.6 * run;
      if (std::abs(x) > half) continue;
      surface.emplace_back(x, -1.0, z);
      surface.emplace_back(x, 1.0, z);
    }
  }
  const double c = std::cos(0.4), s = std::sin(0.4);
  for (Eigen::Vector3d& p : surface) {
    p = ramp.a + Eigen::Vector3d(c * p.x() - s * p.y(), s * p.x() + c * p.y(), p.z());
  }
  for (std::uint64_t k = 0; k < 300; ++k) {
    const std::uint64_t h = hash_key(3, 0, k);
    const Eigen::Vector3d p =
        ramp.a + Eigen::Vector3d(4.5 * (2.0 * unit_float(h) - 1.0),
                                 2.5 * (2.0 * unit_float(mix64(h)) - 1.0),
                                 1.0 * (2.0 * unit_float(mix64(h + 1)) - 1.0));
    double brute = 1e9;
    for (const Eigen::Vector3d& q : surface) brute = std::min(brute, (p - q).norm());
    const double exact = std::abs(obstacle_distance(ramp, p));
    EXPECT_LE(exact, brute + 1e-9) << k;
    EXPECT_GT(exact, brute - 0.02) << k;
    // Rays from free points towards the ramp end on its surface.
    if (world.distance(p) <= 0.0) continue;
    const Eigen::Vector3d d = (ramp.a - p).normalized();
    const Hit hit = world.cast(p, d);
    ASSERT_TRUE(hit.valid());
    EXPECT_NEAR(world.distance(p + hit.t * d), 0.0, 1e-9) << k;
    EXPECT_GT(hit.normal.dot(-d), 0.0);
  }
  EXPECT_NEAR(*world.floor_height(Eigen::Vector2d(10.0, 0.5)), 0.6 - 0.0, 1e-12);
}

}  // namespace
}  // namespace minemap::sim
