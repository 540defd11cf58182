// The run's occupancy map follows the SLAM poses: after keyframes move, the map agrees with
// one built from scratch with the final poses (issue: >= 99.9 % of observed voxels).

#include "minemap/pipeline/pose_following_map.hpp"

#include <gtest/gtest.h>

#include <random>

#include "minemap/core/error.hpp"
#include "minemap/feasible/distance_field.hpp"
#include "minemap/feasible/domain.hpp"
#include "minemap/io/vehicle_config.hpp"
#include "minemap/sim/render.hpp"
#include "minemap/sim/rig.hpp"
#include "minemap/sim/roadway.hpp"

namespace minemap::pipeline {
namespace {

struct Scene {
  sim::Roadway roadway;
  Trajectory poses;  // true world_from_camera, every 3rd rig pose
  std::vector<cv::Mat> depth;
};

const Scene& scene() {
  static const Scene s = [] {
    sim::RoadwayConfig config;
    config.seed = 11;
    config.length_m = 14.0;
    Scene out{sim::generate_roadway(config), {}, {}};
    const Trajectory all = sim::rig_trajectory(out.roadway.route_xy, false, {});
    const sim::Renderer renderer(sim::oak_rgb_camera(), sim::RenderConfig{});
    for (std::size_t i = 0; i < all.size() && out.poses.size() < 60; i += 3) {
      out.poses.push_back(all[i]);
      out.depth.push_back(renderer.render(out.roadway.world, all[i].world_from_camera, i).depth_m);
    }
    return out;
  }();
  return s;
}

double agreement(const occupancy::OccupancyMap& a, const occupancy::OccupancyMap& b) {
  return map_agreement(a, b);
}

constexpr std::size_t kFramesPerKeyframe = 4;

Rigid3d perturbed(const Rigid3d& pose, std::mt19937& rng, double metres, double degrees) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(degrees * M_PI / 180.0, axis));
  return Rigid3d(
      turn * pose.rotation(),
      pose.translation() + Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized() * metres);
}

// Keyframe k is the frame k * kFramesPerKeyframe; each frame is anchored to its keyframe
// with the true relative pose, so the keyframes' poses alone decide the map.
struct Keyframes {
  std::map<std::int64_t, Rigid3d> world_from_keyframe;
  [[nodiscard]] KeyframePoses poses() const {
    return [this](std::int64_t id) -> std::optional<Rigid3d> {
      const auto it = world_from_keyframe.find(id);
      if (it == world_from_keyframe.end()) return std::nullopt;
      return it->second;
    };
  }
};

void add_frames(PoseFollowingMap& map, std::size_t begin, std::size_t end) {
  const Scene& s = scene();
  for (std::size_t i = begin; i < end; ++i) {
    const std::size_t kf = i / kFramesPerKeyframe;
    const Rigid3d keyframe_from_camera =
        s.poses[kf * kFramesPerKeyframe].world_from_camera.inverse() * s.poses[i].world_from_camera;
    map.add_frame(s.depth[i], static_cast<std::int64_t>(kf), keyframe_from_camera);
  }
}

// The keyframes' true poses, and an estimate of them off by 6 cm and 1.5 degrees each.
std::pair<Keyframes, Keyframes> true_and_estimated_keyframes(unsigned seed) {
  const Scene& s = scene();
  std::mt19937 rng(seed);
  Keyframes truth, estimate;
  for (std::size_t i = 0; i < s.poses.size(); i += kFramesPerKeyframe) {
    const auto id = static_cast<std::int64_t>(i / kFramesPerKeyframe);
    truth.world_from_keyframe[id] = s.poses[i].world_from_camera;
    estimate.world_from_keyframe[id] = perturbed(s.poses[i].world_from_camera, rng, 0.06, 1.5);
  }
  return {truth, estimate};
}

TEST(PoseFollowingMap, AgreesWithAMapFromScratchAfterKeyframesMove) {
  const Scene& s = scene();
  auto [truth, estimate] = true_and_estimated_keyframes(5);
  PoseFollowingConfig config;
  config.settle_keyframes = 0;
  PoseFollowingMap map(sim::oak_rgb_camera(), config);
  // The run goes on with the estimated poses; then bundle adjustment (here: the truth) moves
  // the first half of the keyframes, and the run ends.
  add_frames(map, 0, s.poses.size() / 2);
  (void)map.update(estimate.poses(), 1000);
  Keyframes corrected = estimate;
  for (auto& [id, pose] : corrected.world_from_keyframe) {
    if (static_cast<std::size_t>(id) * kFramesPerKeyframe < s.poses.size() / 2) {
      pose = truth.world_from_keyframe[id];
    }
  }
  add_frames(map, s.poses.size() / 2, s.poses.size());
  const RebuildStats rebuilt = map.update(corrected.poses(), 1000);
  EXPECT_GT(rebuilt.keyframes_moved, 0u);
  EXPECT_GT(rebuilt.frames_reintegrated, 0u);
  (void)map.finish(corrected.poses());
  ASSERT_EQ(map.frames_integrated(), s.poses.size());

  const occupancy::OccupancyMap scratch = map.rebuild_from_scratch(corrected.poses());
  const double agree = agreement(map.map(), scratch);
  EXPECT_GE(agree, 0.999) << "agreement " << agree;
  // The perturbation matters: the map built with the first poses differs clearly.
  const occupancy::OccupancyMap stale = map.rebuild_from_scratch(estimate.poses());
  EXPECT_LT(agreement(stale, scratch), 0.99);
}

// With a budget per update (a realtime run's), a re-placement goes on over several calls while
// placing waits, and the map ends voxel for voxel as the one updated all at once.
TEST(PoseFollowingMap, ABudgetPerUpdateSpreadsTheWorkAndEndsWithTheSameMap) {
  const Scene& s = scene();
  auto [truth, estimate] = true_and_estimated_keyframes(5);
  Keyframes corrected = estimate;
  for (auto& [id, pose] : corrected.world_from_keyframe) {
    if (static_cast<std::size_t>(id) * kFramesPerKeyframe < s.poses.size() / 2) {
      pose = truth.world_from_keyframe[id];
    }
  }
  const auto run = [&](std::size_t budget, std::size_t* calls_to_rebuild) {
    PoseFollowingConfig config;
    config.settle_keyframes = 0;
    config.max_frames_per_update = budget;
    auto map = std::make_unique<PoseFollowingMap>(sim::oak_rgb_camera(), config);
    add_frames(*map, 0, s.poses.size() / 2);
    std::size_t calls = 0;
    while (map->frames_integrated() < s.poses.size() / 2 && calls < 1000) {
      (void)map->update(estimate.poses(), 1000);
      ++calls;
    }
    EXPECT_EQ(map->frames_integrated(), s.poses.size() / 2);
    if (budget > 0) {
      EXPECT_EQ(calls, (s.poses.size() / 2 + budget - 1) / budget);
    }
    add_frames(*map, s.poses.size() / 2, s.poses.size());
    // The first update after the correction starts the re-placement; until it is swapped in,
    // no new frame is placed.
    *calls_to_rebuild = 0;
    RebuildStats rebuilt;
    do {
      const std::size_t before = map->frames_integrated();
      rebuilt = map->update(corrected.poses(), 1000);
      ++*calls_to_rebuild;
      if (rebuilt.keyframes_moved == 0) {
        EXPECT_EQ(map->frames_integrated(), before);
      }
    } while (rebuilt.keyframes_moved == 0 && *calls_to_rebuild < 1000);
    EXPECT_GT(rebuilt.frames_reintegrated, 0u);
    if (budget > 0) {
      EXPECT_EQ(*calls_to_rebuild, (rebuilt.frames_reintegrated + budget - 1) / budget);
    }
    (void)map->finish(corrected.poses());
    EXPECT_EQ(map->frames_integrated(), s.poses.size());
    return map;
  };
  std::size_t at_once = 0, spread = 0;
  const auto whole = run(0, &at_once);
  const auto sliced = run(2, &spread);
  EXPECT_EQ(at_once, 1u);
  EXPECT_GT(spread, 2u);
  std::size_t voxels = 0, differ = 0;
  whole->map().for_each_known_voxel([&](const occupancy::VoxelKey& k, float value) {
    ++voxels;
    differ += sliced->map().log_odds(k) != value;
  });
  EXPECT_GT(voxels, 10000u);
  EXPECT_EQ(differ, 0u) << "of " << voxels;
  EXPECT_EQ(whole->map().stats().free_voxels, sliced->map().stats().free_voxels);
  EXPECT_EQ(whole->map().stats().occupied_voxels, sliced->map().stats().occupied_voxels);
}

// Cells where the two domains disagree (status or headings), compared over the fresh build's
// grid by world position; the updated grid's cells beyond it must be unknown and fit nothing.
std::size_t disagreements(const feasible::FeasibleDomain& updated,
                          const feasible::FeasibleDomain& fresh) {
  const feasible::FloorGrid &a = updated.floor(), &b = fresh.floor();
  std::size_t bad = 0;
  for (int iy = 0; iy < a.ny; ++iy) {
    for (int ix = 0; ix < a.nx; ++ix) {
      const std::size_t i = static_cast<std::size_t>(iy) * a.nx + ix;
      const int bx = ix + a.x0 - b.x0, by = iy + a.y0 - b.y0;
      if (!b.contains(bx, by)) {
        bad += a.cells[i].status != feasible::CellStatus::kUnknown || updated.headings().masks[i];
        continue;
      }
      const std::size_t j = static_cast<std::size_t>(by) * b.nx + bx;
      bad += a.cells[i].status != b.cells[j].status ||
             updated.headings().masks[i] != fresh.headings().masks[j];
    }
  }
  return bad;
}

// With change tracking on, the voxels the map reports as changed, by integration and by the
// re-placement of moved keyframes, keep a feasible domain and a distance field equal to ones
// built anew.
TEST(PoseFollowingMap, ItsChangesKeepAFeasibleDomainUpToDate) {
  const Scene& s = scene();
  auto [corrected, estimate] = true_and_estimated_keyframes(7);
  PoseFollowingConfig config;
  config.settle_keyframes = 0;
  config.occupancy.track_changes = true;
  PoseFollowingMap map(sim::oak_rgb_camera(), config);
  const io::VehicleConfig robot = io::read_vehicle_config("config/vehicles/inspection-robot.yaml");
  add_frames(map, 0, 8);
  (void)map.update(estimate.poses(), 1000);
  feasible::FeasibleDomain domain(map.map(), robot);
  feasible::DistanceField field(map.map());
  (void)map.take_changes();
  std::size_t fits = 0, replaced = 0;
  for (std::size_t begin = 8; begin < s.poses.size(); begin += 8) {
    add_frames(map, begin, std::min(begin + 8, s.poses.size()));
    // Halfway, the estimate's keyframes move to the truth: their regions are re-placed.
    const bool correct = begin == 32;
    const RebuildStats r = map.update(correct ? corrected.poses() : estimate.poses(), 1000);
    replaced += r.blocks_replaced;
    if (correct) estimate = corrected;
    const std::vector<occupancy::VoxelKey> changed = map.take_changes();
    domain.update(map.map(), changed);
    field.update(map.map(), changed);
    const feasible::FeasibleDomain fresh(map.map(), robot);
    ASSERT_EQ(disagreements(domain, fresh), 0u) << "after frame " << begin;
    const feasible::DistanceField rebuilt(map.map());
    std::size_t differ = 0, free = 0;
    map.map().for_each_known_voxel([&](const occupancy::VoxelKey& k, float value) {
      if (map.map().model().classify(value) != occupancy::VoxelState::kFree) return;
      ++free;
      differ += field.squared_cells(k) != rebuilt.squared_cells(k);
    });
    ASSERT_EQ(differ, 0u) << "distance field after frame " << begin << " (" << free << " free)";
    fits = fresh.headings().cells_with_any_heading();
  }
  EXPECT_GT(replaced, 100u);
  EXPECT_GT(fits, 50u);
}

// final: the keyframes' poses at the end, each moved from where its frames were placed by
// the given amount; returns the agreement after finish() and the keyframes it re-placed.
std::pair<double, std::size_t> agreement_after_small_moves(double metres, double degrees) {
  const Scene& s = scene();
  std::mt19937 rng(8);
  Keyframes placed, final_poses;
  for (std::size_t i = 0; i < s.poses.size(); i += kFramesPerKeyframe) {
    const auto id = static_cast<std::int64_t>(i / kFramesPerKeyframe);
    placed.world_from_keyframe[id] = s.poses[i].world_from_camera;
    final_poses.world_from_keyframe[id] =
        perturbed(s.poses[i].world_from_camera, rng, metres, degrees);
  }
  PoseFollowingConfig config;
  config.settle_keyframes = 0;
  PoseFollowingMap map(sim::oak_rgb_camera(), config);
  add_frames(map, 0, s.poses.size());
  (void)map.update(placed.poses(), 1000);
  // Under the run's thresholds: nothing is rebuilt while it goes on.
  EXPECT_EQ(map.update(final_poses.poses(), 1000).keyframes_moved, 0u);
  const RebuildStats rebuilt = map.finish(final_poses.poses());
  return {agreement(map.map(), map.rebuild_from_scratch(final_poses.poses())),
          rebuilt.keyframes_moved};
}

TEST(PoseFollowingMap, FinishReplacesWhatMovedUnderTheRunsThreshold) {
  // 4 mm and 0.1 degrees: left alone during the run, but it would flip ~1 % of the voxels.
  const auto [agree, moved] = agreement_after_small_moves(0.004, 0.1);
  EXPECT_GT(moved, 0u);
  EXPECT_GE(agree, 0.999) << "agreement " << agree;
}

TEST(PoseFollowingMap, MovesUnderTheFinishThresholdKeepTheAgreement) {
  const auto [agree, moved] = agreement_after_small_moves(0.00005, 0.0005);
  EXPECT_EQ(moved, 0u);
  EXPECT_GE(agree, 0.999) << "agreement " << agree;
}

TEST(PoseFollowingMap, WaitsForKeyframesToSettle) {
  PoseFollowingConfig config;
  config.settle_keyframes = 3;
  PoseFollowingMap map(sim::oak_rgb_camera(), config);
  Keyframes kf;
  for (std::size_t i = 0; i < 12; i += kFramesPerKeyframe) {
    kf.world_from_keyframe[static_cast<std::int64_t>(i / kFramesPerKeyframe)] =
        scene().poses[i].world_from_camera;
  }
  add_frames(map, 0, 12);  // keyframes 0, 1, 2
  (void)map.update(kf.poses(), 2);
  EXPECT_EQ(map.frames_integrated(), 0u);
  (void)map.update(kf.poses(), 3);  // keyframe 0 has 3 newer ones
  EXPECT_EQ(map.frames_integrated(), kFramesPerKeyframe);
  (void)map.finish(kf.poses());
  EXPECT_EQ(map.frames_integrated(), 12u);
}

TEST(PoseFollowingMap, RefusesAnUnlimitedRange) {
  PoseFollowingConfig config;
  config.occupancy.max_range_m = 0.0;
  EXPECT_THROW(PoseFollowingMap(sim::oak_rgb_camera(), config), InputError);
}

TEST(PoseFollowingMap, SubsampledCameraSeesThePixelsItKeeps) {
  const PinholeCamera full = sim::oak_rgb_camera();
  const PinholeCamera half = subsampled_camera(full, 2);
  const Eigen::Vector3d p(0.3, -0.2, 2.0);
  const Eigen::Vector2d a = *full.project(p), b = *half.project(p);
  EXPECT_NEAR(b.x() * 2, a.x(), 1e-9);
  EXPECT_NEAR(b.y() * 2, a.y(), 1e-9);
}

}  // namespace
}  // namespace minemap::pipeline
