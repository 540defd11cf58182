#include "minemap/sim/scan.hpp"

#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "minemap/cloud/voxel_filter.hpp"
#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/pcd.hpp"

namespace minemap::sim {

namespace fs = std::filesystem;

namespace {

std::string num(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", value);
  return buffer;
}

// Normal from the neighbours' covariance; radius from the local point spacing.
void estimate_discs(ScanScene& scene, const ScanConfig& config) {
  const std::size_t n = scene.points.size();
  scene.normals.resize(n);
  scene.radius_m.resize(n);
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
    const auto neighbors = scene.index.nearest(scene.points[i], config.normal_neighbors);
    Eigen::Vector3f mean = Eigen::Vector3f::Zero();
    for (const auto& nb : neighbors) mean += scene.points[nb.index];
    mean /= static_cast<float>(neighbors.size());
    Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
    for (const auto& nb : neighbors) {
      const Eigen::Vector3f d = scene.points[nb.index] - mean;
      cov += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> solver(cov);
    scene.normals[i] = solver.eigenvectors().col(0).normalized();
    const std::size_t k = std::min<std::size_t>(4, neighbors.size() - 1);
    const double spacing = neighbors[k].distance_m;
    scene.radius_m[i] = static_cast<float>(
        std::clamp(config.radius_scale * spacing, config.min_radius_m, config.max_radius_m));
  });
}

double percentile(std::vector<double> values, double q) {
  const auto k = static_cast<std::size_t>(q * static_cast<double>(values.size() - 1));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

// A point in drift coordinates: a along the principal direction, b across, z up.
struct DriftPoint {
  double a, b, z;
};
struct Station {
  double a, b, floor_z;
};

// Follows the drift slice by slice from a known station; stops where a wall or
// the floor is lost (the end of the scan).
std::vector<Station> walk(const std::vector<std::vector<DriftPoint>>& slices, long start, long step,
                          Station station, const ScanConfig& config) {
  std::vector<Station> out;
  for (long k = start; k >= 0 && k < static_cast<long>(slices.size()); k += step) {
    std::vector<double> floor;
    double left = -1e9, right = 1e9;
    for (const DriftPoint& p : slices[static_cast<std::size_t>(k)]) {
      if (p.z < station.floor_z - 1.5 || p.z > station.floor_z + 6.0) continue;
      if (std::abs(p.b - station.b) < 1.0) floor.push_back(p.z);
      if (std::abs(p.z - station.floor_z - config.camera_height_m) > 0.6) continue;
      if (p.b < station.b) left = std::max(left, p.b);
      if (p.b > station.b) right = std::min(right, p.b);
    }
    const bool has_left = station.b - left < 6.0, has_right = right - station.b < 6.0;
    if (floor.size() < 3 || (!has_left && !has_right)) break;
    station.a = (static_cast<double>(k) + 0.5) * config.slice_step_m;
    station.floor_z =
        std::clamp(percentile(floor, 0.1), station.floor_z - 0.3, station.floor_z + 0.3);
    if (has_left && has_right) {
      station.b = std::clamp(0.5 * (left + right), station.b - 0.3, station.b + 0.3);
    }
    out.push_back(station);
  }
  return out;
}

std::vector<Station> smooth(const std::vector<Station>& stations, double half_window_m) {
  std::vector<Station> out = stations;
  for (std::size_t i = 0; i < stations.size(); ++i) {
    double b = 0.0, z = 0.0;
    int count = 0;
    for (const Station& s : stations) {
      if (std::abs(s.a - stations[i].a) > half_window_m) continue;
      b += s.b;
      z += s.floor_z;
      ++count;
    }
    out[i].b = b / count;
    out[i].floor_z = z / count;
  }
  return out;
}

// Pushes path points away from nearby scan points (walls, roof, clutter) and
// re-smooths, so the camera keeps clearance_m where the drift allows it.
void keep_clear(const ScanScene& scene, std::vector<Eigen::Vector3d>& path, double clearance_m) {
  for (int iteration = 0; iteration < 30; ++iteration) {
    for (Eigen::Vector3d& p : path) {
      const auto nearest = scene.index.nearest(p.cast<float>(), 1);
      const Eigen::Vector3d away = p - scene.points[nearest[0].index].cast<double>();
      const double d = away.norm();
      if (d < clearance_m && d > 1e-6) p += 0.5 * (clearance_m - d) * away / d;
    }
    std::vector<Eigen::Vector3d> smoothed = path;
    for (std::size_t i = 1; i + 1 < path.size(); ++i) {
      smoothed[i] = 0.25 * path[i - 1] + 0.5 * path[i] + 0.25 * path[i + 1];
    }
    path = std::move(smoothed);
  }
}

// The longest stretch of the path whose points all keep clearance_m from the
// scan: side drifts, equipment and the scan's ends cut the centre line.
std::vector<Eigen::Vector3d> longest_clear_run(const ScanScene& scene,
                                               const std::vector<Eigen::Vector3d>& path,
                                               double clearance_m) {
  std::size_t best_begin = 0, best_end = 0, begin = 0;
  for (std::size_t i = 0; i <= path.size(); ++i) {
    const bool clear =
        i < path.size() && scene.index.nearest_distance(path[i].cast<float>()) > clearance_m;
    if (clear) continue;
    if (i - begin > best_end - best_begin) {
      best_begin = begin;
      best_end = i;
    }
    begin = i + 1;
  }
  return {path.begin() + static_cast<std::ptrdiff_t>(best_begin),
          path.begin() + static_cast<std::ptrdiff_t>(best_end)};
}

}  // namespace

void ScanConfig::validate() const {
  if (!(voxel_m > 0.0 && voxel_m <= 1.0)) {
    throw InputError("sim scan: voxel " + num(voxel_m) + " m outside (0, 1]");
  }
  if (normal_neighbors < 5) throw InputError("sim scan: normal neighbours must be >= 5");
  if (!(slice_step_m > 0.0) || !(camera_height_m > 0.0) || !(min_clearance_m >= 0.0)) {
    throw InputError("sim scan: slice step, camera height must be > 0, clearance >= 0");
  }
}

ScanScene load_scan(const fs::path& file, const ScanConfig& config) {
  config.validate();
  if (!fs::is_regular_file(file)) throw InputError(at_file(file, "no such point cloud file"));
  const PointCloud raw = io::read_pcd(file);
  PointCloud cloud = cloud::voxel_downsample(raw, config.voxel_m);
  if (cloud.size() < config.min_points) {
    throw InputError(at_file(file, std::to_string(cloud.size()) +
                                       " points after downsampling, a drift needs at least " +
                                       std::to_string(config.min_points)));
  }
  ScanScene scene{cloud.points, {}, {}, cloud::NearestNeighbors(cloud.points)};
  estimate_discs(scene, config);
  spdlog::info("sim scan: {}: {} points, {} after a {} m voxel grid", file.string(), raw.size(),
               scene.points.size(), config.voxel_m);
  return scene;
}

std::vector<Eigen::Vector3d> drift_centre_line(const ScanScene& scene, const ScanConfig& config) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : scene.points) mean += p.head<2>().cast<double>();
  mean /= static_cast<double>(scene.points.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : scene.points) {
    const Eigen::Vector2d d = p.head<2>().cast<double>() - mean;
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(cov);
  const Eigen::Vector2d u = solver.eigenvectors().col(1), v(-u.y(), u.x());
  std::vector<DriftPoint> drift;
  double a_min = 1e300, a_max = -1e300;
  for (const auto& p : scene.points) {
    const Eigen::Vector2d d = p.head<2>().cast<double>() - mean;
    drift.push_back({d.dot(u), d.dot(v), p.z()});
    a_min = std::min(a_min, drift.back().a);
    a_max = std::max(a_max, drift.back().a);
  }
  const auto n_slices = static_cast<std::size_t>((a_max - a_min) / config.slice_step_m) + 1;
  std::vector<std::vector<DriftPoint>> slices(n_slices);
  for (DriftPoint p : drift) {
    p.a -= a_min;  // each slice also takes its neighbours' points: 2 steps thick
    const auto k = static_cast<long>(p.a / config.slice_step_m);
    for (long j = std::max(0L, k - 1); j <= std::min<long>(k, static_cast<long>(n_slices) - 1); ++j)
      slices[static_cast<std::size_t>(j)].push_back(p);
  }
  const long start = static_cast<long>(n_slices / 2);
  std::vector<double> bs, zs;
  for (const DriftPoint& p : slices[static_cast<std::size_t>(start)]) bs.push_back(p.b);
  if (bs.size() < 10) throw InputError("sim scan: no drift found in the middle of the cloud");
  const double b0 = percentile(bs, 0.5);
  for (const DriftPoint& p : slices[static_cast<std::size_t>(start)]) {
    if (std::abs(p.b - b0) < 1.0) zs.push_back(p.z);
  }
  if (zs.size() < 3) throw InputError("sim scan: no floor found in the middle of the cloud");
  const Station first{0.0, b0, percentile(zs, 0.1)};
  std::vector<Station> back = walk(slices, start, -1, first, config);
  const std::vector<Station> ahead = walk(slices, start + 1, 1, first, config);
  std::reverse(back.begin(), back.end());
  back.insert(back.end(), ahead.begin(), ahead.end());
  const std::vector<Station> stations = smooth(back, config.smoothing_m);
  std::vector<Eigen::Vector3d> path;
  for (const Station& s : stations) {
    const Eigen::Vector2d xy = mean + (s.a + a_min) * u + s.b * v;
    path.emplace_back(xy.x(), xy.y(), s.floor_z + config.camera_height_m);
  }
  keep_clear(scene, path, config.min_clearance_m + 0.4);
  std::vector<Eigen::Vector3d> clear = longest_clear_run(scene, path, config.min_clearance_m + 0.1);
  spdlog::info("sim scan: centre line {:.1f} m, {:.1f} m of it clear of the scan",
               static_cast<double>(path.size()) * config.slice_step_m,
               static_cast<double>(clear.size()) * config.slice_step_m);
  return clear;
}

Trajectory path_trajectory(const std::vector<Eigen::Vector3d>& path,
                           const RigMotionConfig& motion) {
  motion.validate();
  if (path.size() < 2 || (path.back() - path.front()).norm() < 6.0) {
    throw InputError("sim scan: no clear stretch of drift of at least 6 m for the camera");
  }
  std::vector<double> s(path.size(), 0.0);
  for (std::size_t i = 1; i < path.size(); ++i) s[i] = s[i - 1] + (path[i] - path[i - 1]).norm();
  auto at = [&](double arc) {
    arc = std::clamp(arc, 0.0, s.back());
    const auto it = std::upper_bound(s.begin(), s.end(), arc);
    const std::size_t j = std::clamp<std::size_t>(it - s.begin(), 1, s.size() - 1);
    const double t = (arc - s[j - 1]) / std::max(s[j] - s[j - 1], 1e-9);
    return Eigen::Vector3d(path[j - 1] + t * (path[j] - path[j - 1]));
  };
  const double margin = 1.0, drive = s.back() - 2.0 * margin;
  auto frames = static_cast<long>(std::floor(drive / motion.speed_mps * motion.rate_hz)) + 1;
  if (motion.max_frames > 0) frames = std::min<long>(frames, motion.max_frames);
  Trajectory trajectory;
  for (long i = 0; i < frames; ++i) {
    const double t = static_cast<double>(i) / motion.rate_hz, arc = margin + motion.speed_mps * t;
    const Eigen::Vector3d forward = at(arc + 1.0) - at(arc - 1.0);
    const double heading = std::atan2(forward.y(), forward.x());
    const double pitch = -std::atan2(forward.z(), forward.head<2>().norm());
    const Eigen::Matrix3d world_from_body = (Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()) *
                                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()))
                                                .toRotationMatrix();
    trajectory.push_back(
        {t, Rigid3d(Eigen::Quaterniond(world_from_body * body_from_optical()), at(arc))});
  }
  return trajectory;
}

double min_clearance_m(const ScanScene& scene, const Trajectory& trajectory) {
  double clearance = 1e300;
  for (const StampedPose& pose : trajectory) {
    clearance = std::min<double>(
        clearance,
        scene.index.nearest_distance(pose.world_from_camera.translation().cast<float>()));
  }
  return clearance;
}

RecordingSummary write_scan_recording(const fs::path& out, const ScanRecordingConfig& config) {
  config.render.validate();
  const ScanScene scene = load_scan(config.cloud, config.scan);
  Trajectory trajectory;
  try {
    trajectory = path_trajectory(drift_centre_line(scene, config.scan), config.motion);
  } catch (const InputError& e) {
    throw InputError(at_file(config.cloud, e.what()));
  }
  const double clearance = min_clearance_m(scene, trajectory);
  if (clearance < config.scan.min_clearance_m) {
    throw InputError(
        at_file(config.cloud, "camera path comes " + num(clearance) + " m close to the scan (< " +
                                  num(config.scan.min_clearance_m) + " m): not inside a drift"));
  }
  spdlog::info("sim scan: {} frames, clearance {:.2f} m", trajectory.size(), clearance);
  const PinholeCamera camera = oak_rgb_camera();
  const NoiseTable texture(mix64(config.render.seed ^ 0x5ca9ULL));
  const RecordingSummary summary = write_frame_sequence(out, trajectory, false, [&](std::size_t i) {
    RenderedFrame f = render_scan_frame(scene, camera, config.render, texture,
                                        trajectory[i].world_from_camera, i);
    return FrameImages{f.rgb, f.depth_m, {}, {}};
  });
  spdlog::info("sim scan: {} frames rendered and written in {:.1f} s ({:.1f} frames/s)",
               summary.frames, summary.render_seconds,
               summary.frames / std::max(summary.render_seconds, 1e-9));
  const nlohmann::json meta = {{"generator", "minemap sim scan"},
                               {"preset", "scan"},
                               {"seed", config.render.seed},
                               {"world",
                                {{"layout", "scan"},
                                 {"cloud", config.cloud.string()},
                                 {"points", scene.points.size()},
                                 {"voxel_m", config.scan.voxel_m},
                                 {"min_clearance_m", clearance}}},
                               {"conditions",
                                {{"lighting", "headlamp"},
                                 {"dust_density", config.render.dust_density},
                                 {"texture_contrast", config.render.texture_contrast}}},
                               {"rig",
                                {{"mount", "path"},
                                 {"camera_height_m", config.scan.camera_height_m},
                                 {"speed_mps", config.motion.speed_mps},
                                 {"rate_hz", config.motion.rate_hz}}},
                               {"depth_sensor",
                                {{"baseline_m", config.render.depth.baseline_m},
                                 {"disparity_noise_px", config.render.depth.disparity_noise_px},
                                 {"noise", config.render.depth.noise},
                                 {"min_range_m", config.render.depth.min_range_m},
                                 {"max_range_m", config.render.depth.max_range_m},
                                 {"depth_scale", 5000.0}}},
                               {"frames", summary.frames},
                               {"duration_s", summary.duration_s},
                               {"path_length_m", summary.path_length_m}};
  io::write_text_atomically(out / "metadata.json", meta.dump(2) + "\n");
  return summary;
}

}  // namespace minemap::sim
