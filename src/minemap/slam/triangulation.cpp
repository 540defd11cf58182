#include "minemap/slam/triangulation.hpp"

#include <Eigen/SVD>
#include <cmath>

#include "minemap/slam/matcher.hpp"

namespace minemap::slam {

namespace {

Eigen::Vector3d normalized_ray(const RgbdCamera& camera, const Eigen::Vector2d& pixel) {
  return {(pixel.x() - camera.cx) / camera.fx, (pixel.y() - camera.cy) / camera.fy, 1.0};
}

// Fundamental matrix with x_b^T F x_a = 0 for pixels of a and b.
Eigen::Matrix3d fundamental(const KeyFrame& a, const KeyFrame& b, const RgbdCamera& camera) {
  const Rigid3d b_from_a = b.camera_from_world * a.camera_from_world.inverse();
  const Eigen::Matrix3d essential = skew(b_from_a.translation()) * b_from_a.rotation_matrix();
  Eigen::Matrix3d k_inverse;
  k_inverse << 1.0 / camera.fx, 0.0, -camera.cx / camera.fx, 0.0, 1.0 / camera.fy,
      -camera.cy / camera.fy, 0.0, 0.0, 1.0;
  return k_inverse.transpose() * essential * k_inverse;
}

double sigma2(const RgbdCamera& camera, int octave) {
  return 1.0 / camera.level_information[static_cast<std::size_t>(octave)];
}

// Squared pixel error of the point in keyframe `kf` at feature f (with the weighted
// virtual-stereo coordinate where f has depth) against the octave's chi-square bound.
bool reprojects(const KeyFrame& kf, const Feature& f, const Eigen::Vector3d& point_world,
                const RgbdCamera& camera, const TriangulationConfig& config) {
  const Eigen::Vector3d p = kf.camera_from_world * point_world;
  if (p.z() <= 0.0) return false;
  const Eigen::Vector2d pixel = camera.project(p);
  double error = (pixel - f.pixel).squaredNorm();
  if (f.has_depth()) {
    const double du = (pixel.x() - camera.bf / p.z()) - f.u_right;
    error += f.stereo_weight * du * du;
  }
  const double bound = f.has_depth() ? config.chi2_stereo : config.chi2_mono;
  return error < bound * sigma2(camera, f.octave);
}

// Cosine of the parallax the depth reading of f offers (the virtual stereo pair); above 1
// where f has no depth, so that any real parallax beats it.
double stereo_parallax_cosine(const Feature& f, const RgbdCamera& camera) {
  if (!f.has_depth()) return 2.0;
  const double baseline = camera.bf / camera.fx;
  return std::cos(2.0 * std::atan2(0.5 * baseline, f.depth_m));
}

}  // namespace

std::vector<FeaturePair> match_for_triangulation(const KeyFrame& a, const KeyFrame& b,
                                                 const RgbdCamera& camera,
                                                 const TriangulationConfig& config) {
  const Eigen::Matrix3d f_ab = fundamental(a, b, camera);
  // The epipole in b (a's centre seen from b): mono matches near it carry no depth.
  const Eigen::Vector3d a_center_in_b = b.camera_from_world * a.center_world();
  const bool epipole_in_front = a_center_in_b.z() > 0.0;
  const Eigen::Vector2d epipole =
      epipole_in_front ? camera.project(a_center_in_b) : Eigen::Vector2d();
  std::vector<int> best_source(b.frame.size(), -1), best_distance(b.frame.size(), 256);
  for (std::size_t i = 0; i < a.frame.size(); ++i) {
    if (a.points[i] != kNoId) continue;
    const Feature& fa = a.frame.features[i];
    const Eigen::Vector3d line = f_ab * Eigen::Vector3d(fa.pixel.x(), fa.pixel.y(), 1.0);
    const double line_norm2 = line.head<2>().squaredNorm();
    if (line_norm2 <= 0.0) continue;
    int best = 256, second = 256, best_index = -1;
    for (std::size_t j = 0; j < b.frame.size(); ++j) {
      if (b.points[j] != kNoId) continue;
      const int d = hamming_distance(a.frame.descriptors[i], b.frame.descriptors[j]);
      if (d > config.max_distance || d >= second) continue;
      const Feature& fb = b.frame.features[j];
      const double scale = camera.level_scales[static_cast<std::size_t>(fb.octave)];
      if (!fa.has_depth() && !fb.has_depth() && epipole_in_front &&
          (fb.pixel - epipole).norm() < 10.0 * scale) {
        continue;
      }
      const double along = line.dot(Eigen::Vector3d(fb.pixel.x(), fb.pixel.y(), 1.0));
      if (along * along / line_norm2 > config.epipolar_chi2 * scale * scale) continue;
      if (d < best) {
        second = best;
        best = d;
        best_index = static_cast<int>(j);
      } else {
        second = d;
      }
    }
    if (best_index < 0 || best > config.ratio * second) continue;
    const auto j = static_cast<std::size_t>(best_index);
    if (best < best_distance[j]) {
      best_distance[j] = best;
      best_source[j] = static_cast<int>(i);
    }
  }
  std::vector<FeaturePair> matches;
  std::vector<float> angle_differences;
  for (std::size_t j = 0; j < b.frame.size(); ++j) {
    if (best_source[j] < 0) continue;
    matches.push_back({best_source[j], static_cast<int>(j)});
    angle_differences.push_back(
        b.frame.features[j].angle_rad -
        a.frame.features[static_cast<std::size_t>(best_source[j])].angle_rad);
  }
  std::vector<bool> keep(matches.size(), true);
  for (std::size_t drop : inconsistent_rotations(angle_differences)) keep[drop] = false;
  std::vector<FeaturePair> consistent;
  for (std::size_t k = 0; k < matches.size(); ++k) {
    if (keep[k]) consistent.push_back(matches[k]);
  }
  return consistent;
}

std::optional<Eigen::Vector3d> triangulate_linear(const Rigid3d& a_from_world,
                                                  const Eigen::Vector3d& ray_a,
                                                  const Rigid3d& b_from_world,
                                                  const Eigen::Vector3d& ray_b) {
  Eigen::Matrix4d system;
  auto add_rows = [&system](int row, const Rigid3d& pose, const Eigen::Vector3d& ray) {
    Eigen::Matrix<double, 3, 4> projection;
    projection.leftCols<3>() = pose.rotation_matrix();
    projection.col(3) = pose.translation();
    system.row(row) = ray.x() * projection.row(2) - projection.row(0);
    system.row(row + 1) = ray.y() * projection.row(2) - projection.row(1);
  };
  add_rows(0, a_from_world, ray_a / ray_a.z());
  add_rows(2, b_from_world, ray_b / ray_b.z());
  const Eigen::JacobiSVD<Eigen::Matrix4d> svd(system, Eigen::ComputeFullV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  if (std::abs(x.w()) < 1e-12) return std::nullopt;
  return Eigen::Vector3d(x.head<3>() / x.w());
}

std::optional<Eigen::Vector3d> triangulate_match(const KeyFrame& a, const KeyFrame& b,
                                                 const FeaturePair& match, const RgbdCamera& camera,
                                                 const TriangulationConfig& config) {
  const Feature& fa = a.frame.features[static_cast<std::size_t>(match.first)];
  const Feature& fb = b.frame.features[static_cast<std::size_t>(match.second)];
  const Eigen::Vector3d ray_a = normalized_ray(camera, fa.pixel);
  const Eigen::Vector3d ray_b = normalized_ray(camera, fb.pixel);
  const Eigen::Vector3d world_ray_a = a.camera_from_world.rotation().inverse() * ray_a;
  const Eigen::Vector3d world_ray_b = b.camera_from_world.rotation().inverse() * ray_b;
  const double cos_rays = world_ray_a.dot(world_ray_b) / (world_ray_a.norm() * world_ray_b.norm());
  const double cos_stereo_a = stereo_parallax_cosine(fa, camera);
  const double cos_stereo_b = stereo_parallax_cosine(fb, camera);
  const double cos_stereo = std::min(cos_stereo_a, cos_stereo_b);
  std::optional<Eigen::Vector3d> position;
  if (cos_rays > 0.0 && cos_rays < cos_stereo &&
      (fa.has_depth() || fb.has_depth() || cos_rays < config.max_parallax_cosine)) {
    position = triangulate_linear(a.camera_from_world, ray_a, b.camera_from_world, ray_b);
  } else if (fa.has_depth() && cos_stereo_a <= cos_stereo_b) {
    position = a.camera_from_world.inverse() * camera.unproject(fa.pixel, fa.depth_m);
  } else if (fb.has_depth()) {
    position = b.camera_from_world.inverse() * camera.unproject(fb.pixel, fb.depth_m);
  }
  if (!position || !position->allFinite()) return std::nullopt;
  if (!reprojects(a, fa, *position, camera, config) ||
      !reprojects(b, fb, *position, camera, config)) {
    return std::nullopt;
  }
  const double distance_a = (*position - a.center_world()).norm();
  const double distance_b = (*position - b.center_world()).norm();
  if (distance_a <= 0.0 || distance_b <= 0.0) return std::nullopt;
  const double distance_ratio = distance_b / distance_a;
  const double octave_ratio = camera.level_scales[static_cast<std::size_t>(fa.octave)] /
                              camera.level_scales[static_cast<std::size_t>(fb.octave)];
  const double factor =
      config.scale_consistency * (camera.level_scales.size() > 1 ? camera.level_scales[1] : 1.2);
  if (distance_ratio * factor < octave_ratio || distance_ratio > octave_ratio * factor) {
    return std::nullopt;
  }
  return position;
}

std::vector<MapPointId> triangulate_new_points(MapStore& map, KeyFrameId keyframe,
                                               const RgbdCamera& camera,
                                               const TriangulationConfig& config) {
  std::vector<MapPointId> created;
  const KeyFrame& kf = map.keyframe(keyframe);
  for (KeyFrameId n : map.best_covisible(keyframe, config.neighbours)) {
    const KeyFrame& neighbour = map.keyframe(n);
    if ((neighbour.center_world() - kf.center_world()).norm() < config.min_baseline_m) continue;
    for (const FeaturePair& match : match_for_triangulation(kf, neighbour, camera, config)) {
      const std::optional<Eigen::Vector3d> position =
          triangulate_match(kf, neighbour, match, camera, config);
      if (!position) continue;
      const MapPointId p = map.add_map_point(*position, keyframe);
      map.add_observation(p, keyframe, match.first);
      map.add_observation(p, n, match.second);
      map.update_point_statistics(p);
      created.push_back(p);
    }
  }
  return created;
}

}  // namespace minemap::slam
