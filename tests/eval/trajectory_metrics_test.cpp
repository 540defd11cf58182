#include "minemap/eval/trajectory_metrics.hpp"

#include <gtest/gtest.h>

#include <random>

#include "minemap/core/error.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "support/test_data.hpp"

namespace minemap::eval {
namespace {

// A wavy 3D path with rotations, sampled at 30 Hz.
Trajectory synthetic_reference(int n) {
  Trajectory t;
  for (int i = 0; i < n; ++i) {
    const double s = i / 30.0;
    const Eigen::Quaterniond q(
        Eigen::AngleAxisd(0.3 * std::sin(s), Eigen::Vector3d::UnitZ()) *
        Eigen::AngleAxisd(0.2 * std::cos(0.7 * s), Eigen::Vector3d::UnitX()));
    t.push_back({100.0 + s, Rigid3d(q, Eigen::Vector3d(s, std::sin(s), 0.3 * std::cos(2 * s)))});
  }
  return t;
}

Trajectory transformed_copy(const Trajectory& t, const Similarity3d& sim, double noise_m,
                            unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise_m);
  Trajectory out;
  for (const StampedPose& p : t) {
    const Rigid3d moved = sim.apply(p.world_from_camera);
    out.push_back(
        {p.timestamp_s,
         Rigid3d(moved.rotation(), moved.translation() + Eigen::Vector3d(n(rng), n(rng), n(rng)))});
  }
  return out;
}

TEST(ErrorStatistics, MatchesNumpyDefinitions) {
  const ErrorStatistics s = compute_statistics({1.0, 2.0, 3.0, 4.0});
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.sse, 30.0);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));  // population
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_EQ(s.pairs, 4u);
  EXPECT_THROW((void)compute_statistics({}), InputError);
}

TEST(Ape, Se3AlignmentRemovesAKnownRigidOffsetExactly) {
  const Trajectory reference = synthetic_reference(300);
  Similarity3d offset;
  offset.rotation =
      Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, 1, -0.2).normalized()).toRotationMatrix();
  offset.translation = Eigen::Vector3d(5, -2, 1);
  const Trajectory estimate = transformed_copy(reference, offset, 0.0, 1);
  EXPECT_GT(compute_ape(reference, estimate, {}).statistics.rmse, 1.0);
  const PoseErrorResult aligned =
      compute_ape(reference, estimate, {{}, Alignment::kSe3, -1, PoseRelation::kTranslation});
  EXPECT_LT(aligned.statistics.rmse, 1e-9);
  EXPECT_EQ(aligned.statistics.pairs, 300u);
  const PoseErrorResult rotation =
      compute_ape(reference, estimate, {{}, Alignment::kSe3, -1, PoseRelation::kRotationAngleDeg});
  EXPECT_LT(rotation.statistics.max, 1e-6);
}

TEST(Ape, Sim3RecoversScaleAndNoiseLevel) {
  const Trajectory reference = synthetic_reference(900);
  Similarity3d offset;
  offset.rotation = Eigen::AngleAxisd(-0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  offset.translation = Eigen::Vector3d(1, 2, 3);
  offset.scale = 0.37;  // monocular-like scale
  const double sigma = 0.01;
  const Trajectory estimate = transformed_copy(reference, offset, sigma * 0.37, 2);
  const PoseErrorResult se3 =
      compute_ape(reference, estimate, {{}, Alignment::kSe3, -1, PoseRelation::kTranslation});
  const PoseErrorResult sim3 =
      compute_ape(reference, estimate, {{}, Alignment::kSim3, -1, PoseRelation::kTranslation});
  EXPECT_GT(se3.statistics.rmse, 0.1);
  EXPECT_NEAR(1.0 / sim3.alignment.scale, 0.37, 0.37 * 0.01);
  // Isotropic 3D noise of std sigma: RMSE of the norm is sigma * sqrt(3).
  EXPECT_NEAR(sim3.statistics.rmse, sigma * std::sqrt(3.0), 0.1 * sigma * std::sqrt(3.0));
}

TEST(Ape, AssociationHonoursMaxDifferenceAndOffset) {
  const Trajectory reference = synthetic_reference(100);
  Trajectory estimate = reference;
  // A clock offset of 15.5 frames: no stamp within 10 ms of a reference stamp.
  for (StampedPose& p : estimate) p.timestamp_s += 0.5167;
  EXPECT_THROW((void)compute_ape(reference, estimate, {}), InputError);
  ApeConfig config;
  config.association.offset_s = -0.5167;
  const PoseErrorResult r = compute_ape(reference, estimate, config);
  EXPECT_EQ(r.statistics.pairs, 100u);
  EXPECT_LT(r.statistics.max, 1e-12);
  // Every second pose with a stamp 20 ms off: only half associate at 10 ms.
  Trajectory sparse = reference;
  for (std::size_t i = 1; i < sparse.size(); i += 2) sparse[i].timestamp_s += 0.015;
  EXPECT_EQ(compute_ape(reference, sparse, {}).statistics.pairs, 50u);
}

TEST(Ape, NToAlignUsesOnlyTheFirstPairs) {
  const Trajectory reference = synthetic_reference(300);
  Trajectory estimate = reference;
  // Second half drifts by 1 m: aligning on the first 100 poses leaves it visible.
  for (std::size_t i = 150; i < estimate.size(); ++i) {
    estimate[i].world_from_camera =
        Rigid3d(estimate[i].world_from_camera.rotation(),
                estimate[i].world_from_camera.translation() + Eigen::Vector3d(1, 0, 0));
  }
  const PoseErrorResult first =
      compute_ape(reference, estimate, {{}, Alignment::kSe3, 100, PoseRelation::kTranslation});
  EXPECT_NEAR(first.statistics.max, 1.0, 1e-9);
  EXPECT_NEAR(first.statistics.min, 0.0, 1e-9);
}

TEST(Rpe, ConstantOffsetHasNoRelativeErrorAndDriftShowsPerDelta) {
  const Trajectory reference = synthetic_reference(301);
  Similarity3d offset;
  offset.translation = Eigen::Vector3d(10, 0, 0);
  offset.rotation = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT(compute_rpe(reference, transformed_copy(reference, offset, 0.0, 3), {}).statistics.max,
            1e-9);

  // A drift of 1 mm per frame along world x, no rotation error.
  Trajectory drifting = reference;
  for (std::size_t i = 0; i < drifting.size(); ++i) {
    drifting[i].world_from_camera =
        Rigid3d(drifting[i].world_from_camera.rotation(),
                drifting[i].world_from_camera.translation() + Eigen::Vector3d(0.001 * i, 0, 0));
  }
  RpeConfig config;
  config.delta = 10;
  const PoseErrorResult r = compute_rpe(reference, drifting, config);
  EXPECT_EQ(r.statistics.pairs, 30u);  // evo: consecutive non-overlapping pairs
  EXPECT_NEAR(r.statistics.mean, 0.01, 1e-9);
  config.all_pairs = true;
  EXPECT_EQ(compute_rpe(reference, drifting, config).statistics.pairs, 291u);
  config.all_pairs = false;
  config.delta = 1.0;
  config.delta_unit = DeltaUnit::kMeters;
  const PoseErrorResult metres = compute_rpe(reference, drifting, config);
  EXPECT_GT(metres.statistics.pairs, 5u);
  EXPECT_GT(metres.statistics.mean, 0.01);
}

TEST(Rpe, AllPairsInMetresFindThePoseOneDeltaAhead) {
  Trajectory line;
  for (int i = 0; i < 100; ++i) {
    line.push_back({static_cast<double>(i), Rigid3d(Eigen::Quaterniond::Identity(),
                                                    Eigen::Vector3d(0.1 * i, 0.02 * (i % 2), 0))});
  }
  RpeConfig config;
  config.delta = 1.0;
  config.delta_unit = DeltaUnit::kMeters;
  config.all_pairs = true;
  config.relative_delta_tolerance = 0.05;
  const PoseErrorResult r = compute_rpe(line, line, config);
  // Each step travels sqrt(0.1^2 + 0.02^2) = 0.10198 m: 10 steps = 1.0198 m.
  EXPECT_EQ(r.statistics.pairs, 90u);
  EXPECT_LT(r.statistics.max, 1e-12);
}

// evo's id_pairs_from_delta in metres, written straight from its definition (a full argmin
// over every later pose, no search shortcut), as the independent check of rpe_pairs.
std::vector<std::pair<std::size_t, std::size_t>> evo_pairs_by_path(
    const std::vector<Rigid3d>& poses, double delta, double tolerance, bool all_pairs) {
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  if (all_pairs) {
    std::vector<double> d{0.0};
    for (std::size_t i = 1; i < poses.size(); ++i)
      d.push_back(d.back() + (poses[i].translation() - poses[i - 1].translation()).norm());
    for (std::size_t i = 0; i + 1 < d.size(); ++i) {
      std::size_t best = i + 1;
      for (std::size_t j = i + 1; j < d.size(); ++j) {
        if (std::abs((d[j] - d[i]) - delta) < std::abs((d[best] - d[i]) - delta)) best = j;
      }
      if (std::abs((d[best] - d[i]) - delta) <= tolerance) pairs.emplace_back(i, best);
    }
    return pairs;
  }
  std::vector<std::size_t> ids;
  double path = 0.0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    path += (poses[i].translation() - poses[i == 0 ? 0 : i - 1].translation()).norm();
    if (path >= delta) {
      ids.push_back(i);
      path = 0.0;
    }
  }
  for (std::size_t k = 0; k + 1 < ids.size(); ++k) pairs.emplace_back(ids[k], ids[k + 1]);
  return pairs;
}

TEST(Rpe, FractionalFrameDeltaIsTruncatedAsEvo) {
  const Trajectory reference = synthetic_reference(301);
  RpeConfig config;
  config.delta = 2.7;  // evo: int(2.7) = 2
  config.all_pairs = true;
  EXPECT_EQ(compute_rpe(reference, reference, config).statistics.pairs, 299u);
  config.all_pairs = false;
  EXPECT_EQ(compute_rpe(reference, reference, config).statistics.pairs, 150u);
  config.delta = 0.5;
  EXPECT_THROW((void)compute_rpe(reference, reference, config), InputError);
}

TEST(Rpe, PairsAreChosenOnTheEstimateUnlessAskedForTheReference) {
  // The reference moves 0.125 m per frame, the estimate 0.25 m: 1 m is 8 frames on the
  // reference's path and 4 on the estimate's (exact in binary, no rounding at the threshold).
  Trajectory reference, estimate;
  for (int i = 0; i < 100; ++i) {
    reference.push_back(
        {i * 0.1, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.125 * i, 0, 0))});
    estimate.push_back(
        {i * 0.1, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.25 * i, 0, 0))});
  }
  RpeConfig config;
  config.delta = 1.0;
  config.delta_unit = DeltaUnit::kMeters;
  const PoseErrorResult on_estimate = compute_rpe(reference, estimate, config);
  EXPECT_EQ(on_estimate.statistics.pairs, 23u);          // poses 4, 8, ..., 96
  EXPECT_NEAR(on_estimate.statistics.mean, 0.5, 1e-12);  // 1 m estimated, 0.5 m true
  config.pairs_from_reference = true;
  const PoseErrorResult on_reference = compute_rpe(reference, estimate, config);
  EXPECT_EQ(on_reference.statistics.pairs, 11u);  // poses 8, 16, ..., 96
  EXPECT_NEAR(on_reference.statistics.mean, 1.0, 1e-12);
}

TEST(Rpe, AllPairsInMetresUseEvosDefaultTolerance) {
  // Steps of 0.31 m: no pose is exactly 1 m along, the nearest is 0.93 m on. evo's default
  // tolerance (0.1 x delta) keeps those pairs; a tolerance of 0 keeps none.
  Trajectory line;
  for (int i = 0; i < 50; ++i) {
    line.push_back({static_cast<double>(i),
                    Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.31 * i, 0, 0))});
  }
  RpeConfig config;
  config.delta = 1.0;
  config.delta_unit = DeltaUnit::kMeters;
  config.all_pairs = true;
  EXPECT_EQ(compute_rpe(line, line, config).statistics.pairs, 47u);  // (i, i + 3)
  config.relative_delta_tolerance = 0.0;
  EXPECT_THROW((void)compute_rpe(line, line, config), InputError);
}

TEST(Rpe, MetresMatchEvosDefinitionOnRealFreiburg1Xyz) {
  MINEMAP_REQUIRE_DATA(folder, "tum_rgbd_freiburg1_xyz");
  const Trajectory reference = io::read_tum_trajectory(folder / "groundtruth.txt");
  const Trajectory estimate =
      io::read_tum_trajectory(folder / "estimates/orb_slam2_rgbd/CameraTrajectory.txt");
  const AssociatedTrajectories matched = associate(reference, estimate, {});
  for (const bool all_pairs : {true, false}) {
    for (const double delta_m : {0.1, 0.5, 1.0}) {
      RpeConfig config;
      config.delta = delta_m;
      config.delta_unit = DeltaUnit::kMeters;
      config.all_pairs = all_pairs;
      const auto expected = evo_pairs_by_path(matched.estimate, delta_m, 0.1 * delta_m, all_pairs);
      EXPECT_EQ(rpe_pairs(matched.estimate, config), expected)
          << "delta " << delta_m << " m, all pairs " << all_pairs;
      ASSERT_FALSE(expected.empty());
      const PoseErrorResult r = compute_rpe(reference, estimate, config);
      ASSERT_EQ(r.statistics.pairs, expected.size());
      // The error of each pair, as evo's rpe_base: inv(inv(Q_i) Q_j) inv(P_i) P_j.
      double sse = 0.0;
      for (const auto& [i, j] : expected) {
        const Rigid3d q = matched.reference[i].inverse() * matched.reference[j];
        const Rigid3d p = matched.estimate[i].inverse() * matched.estimate[j];
        sse += (q.inverse() * p).translation().squaredNorm();
      }
      EXPECT_NEAR(r.statistics.sse, sse, 1e-12);
    }
  }
}

TEST(Ape, RealOrbSlam2OnFreiburg1Xyz) {
  MINEMAP_REQUIRE_DATA(folder, "tum_rgbd_freiburg1_xyz");
  const Trajectory reference = io::read_tum_trajectory(folder / "groundtruth.txt");
  const Trajectory estimate =
      io::read_tum_trajectory(folder / "estimates/orb_slam2_rgbd/CameraTrajectory.txt");
  const PoseErrorResult r =
      compute_ape(reference, estimate, {{}, Alignment::kSe3, -1, PoseRelation::kTranslation});
  // The data scout's independent check: 0.0099 m over ~790 pairs.
  EXPECT_NEAR(r.statistics.rmse, 0.0099, 0.0006);
  EXPECT_GE(r.statistics.pairs, 780u);
  EXPECT_LE(r.statistics.pairs, 792u);
  EXPECT_LT(r.statistics.median, r.statistics.rmse);
}

}  // namespace
}  // namespace minemap::eval
