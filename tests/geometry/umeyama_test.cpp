#include "minemap/geometry/umeyama.hpp"

#include <gtest/gtest.h>

#include <random>

#include "minemap/core/error.hpp"

namespace minemap {
namespace {

TEST(Umeyama, RecoversKnownSimilarityExactly) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-5, 5);
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d translation(1.0, -3.0, 0.25);
  const double scale = 2.5;
  std::vector<Eigen::Vector3d> source, target;
  for (int i = 0; i < 50; ++i) {
    source.emplace_back(u(rng), u(rng), u(rng));
    target.push_back(scale * rotation * source.back() + translation);
  }
  const Similarity3d sim = umeyama_alignment(source, target, true);
  EXPECT_NEAR((sim.rotation - rotation).norm(), 0.0, 1e-10);
  EXPECT_NEAR((sim.translation - translation).norm(), 0.0, 1e-10);
  EXPECT_NEAR(sim.scale, scale, 1e-10);
  const Similarity3d rigid = umeyama_alignment(source, target, false);
  EXPECT_DOUBLE_EQ(rigid.scale, 1.0);
  EXPECT_NEAR((rigid.rotation - rotation).norm(), 0.0, 1e-10);  // rotation is scale-independent
}

TEST(Umeyama, NoisyInputStaysClose) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-5, 5);
  std::normal_distribution<double> noise(0, 0.01);
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(-1.2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  std::vector<Eigen::Vector3d> source, target;
  for (int i = 0; i < 500; ++i) {
    source.emplace_back(u(rng), u(rng), u(rng));
    target.push_back(rotation * source.back() +
                     Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  const Similarity3d sim = umeyama_alignment(source, target, true);
  EXPECT_NEAR(sim.scale, 1.0, 2e-3);
  EXPECT_LT((sim.rotation - rotation).norm(), 5e-3);
  EXPECT_NEAR(sim.rotation.determinant(), 1.0, 1e-12);  // never a reflection
}

TEST(Umeyama, RejectsTooFewOrDegeneratePoints) {
  EXPECT_THROW((void)umeyama_alignment({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {1, 0, 0}}, false),
               InputError);
  const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  EXPECT_THROW((void)umeyama_alignment(line, line, false), InputError);
}

}  // namespace
}  // namespace minemap
