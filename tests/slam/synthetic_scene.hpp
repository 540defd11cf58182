#pragma once
// Analytic scenes for the SLAM tests: random 3D points with random descriptors, seen by
// an ideal camera at known poses, so every match, pose and point has a ground truth.

#include <Eigen/Geometry>
#include <random>
#include <vector>

#include "minemap/slam/frame.hpp"
#include "minemap/slam/map_store.hpp"

namespace minemap::slam::test {

inline PinholeCamera test_pinhole() {
  PinholeCamera c;
  c.width = 640;
  c.height = 480;
  c.fx = 517.3;
  c.fy = 516.5;
  c.cx = 318.6;
  c.cy = 255.3;
  return c;
}

inline RgbdCamera test_camera() {
  std::vector<double> scales;
  for (int level = 0; level < 8; ++level) scales.push_back(std::pow(1.2, level));
  return RgbdCamera::create(test_pinhole(), {}, scales);
}

struct Scene {
  std::vector<Eigen::Vector3d> points_world;
  std::vector<Descriptor> descriptors;
};

// Points in a box in front of the world origin (z from 1.5 to 4 m).
inline Scene random_scene(std::size_t n, std::uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> x(-2.0, 2.0), y(-1.5, 1.5), z(1.5, 4.0);
  Scene scene;
  for (std::size_t i = 0; i < n; ++i) {
    scene.points_world.emplace_back(x(random), y(random), z(random));
    Descriptor d;
    for (auto& word : d) word = (std::uint64_t{random()} << 32) | random();
    scene.descriptors.push_back(d);
  }
  return scene;
}

inline Rigid3d pose_from(double roll, double pitch, double yaw, const Eigen::Vector3d& t) {
  const Eigen::Quaterniond q = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
  return Rigid3d(q, t);
}

// The frame a camera at camera_from_world sees: one feature per visible point (in scene
// order), pixel noise of sigma_px, descriptors with `flipped_bits` random bits changed.
// point_of_feature receives the scene index of each feature.
inline Frame render_frame(const Scene& scene, const Rigid3d& camera_from_world,
                          const RgbdCamera& camera, double sigma_px, int flipped_bits,
                          std::uint32_t seed,
                          std::vector<std::size_t>* point_of_feature = nullptr) {
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, sigma_px);
  std::uniform_int_distribution<int> bit(0, 255);
  Frame frame;
  for (std::size_t i = 0; i < scene.points_world.size(); ++i) {
    const Eigen::Vector3d p = camera_from_world * scene.points_world[i];
    if (p.z() < 0.3) continue;
    const Eigen::Vector2d pixel = camera.project(p) + Eigen::Vector2d(noise(random), noise(random));
    if (!camera.in_image(pixel)) continue;
    Feature f;
    f.pixel = pixel;
    f.depth_m = p.z();
    f.u_right = pixel.x() - camera.bf / p.z() + noise(random);
    frame.features.push_back(f);
    Descriptor d = scene.descriptors[i];
    for (int k = 0; k < flipped_bits; ++k) {
      const int b = bit(random);
      d[static_cast<std::size_t>(b / 64)] ^= std::uint64_t{1} << (b % 64);
    }
    frame.descriptors.push_back(d);
    if (point_of_feature) point_of_feature->push_back(i);
  }
  frame.grid = FeatureGrid(camera, frame.features);
  return frame;
}

inline double translation_error(const Rigid3d& a, const Rigid3d& b) {
  return (a.inverse().translation() - b.inverse().translation()).norm();
}

}  // namespace minemap::slam::test
