// Splatting renderer of the real-mine mode: every scan point is a disc in its
// tangent plane; a pixel takes the nearest disc its ray passes through.

#include <algorithm>
#include <cmath>
#include <limits>

#include "minemap/sim/scan.hpp"

namespace minemap::sim {

namespace {

constexpr float kMaxRadiusPx = 60.0f;
constexpr float kAirlight = 0.22f;  // dust lit by the headlamp, as in the roadway's `uneven`

enum ScanStream : std::uint64_t {
  kColorNoise = 21,
  kDepthNoise,
  kDrop,
  kDustSpeck,
  kDustDepth,
};

struct SplatBuffer {
  cv::Mat depth;            // CV_32FC1, z of the nearest hit (inf: none)
  std::vector<int> surfel;  // index of the disc that won each pixel, -1: none
};

void splat(const PinholeCamera& cam, const Eigen::Vector3f& p, const Eigen::Vector3f& n, float r,
           float far_m, int index, SplatBuffer& buffer) {
  if (p.z() < 0.05f || p.z() > far_m + r) return;
  const auto fx = static_cast<float>(cam.fx), fy = static_cast<float>(cam.fy);
  const auto cx = static_cast<float>(cam.cx), cy = static_cast<float>(cam.cy);
  const float u = fx * p.x() / p.z() + cx, v = fy * p.y() / p.z() + cy;
  const float r_px = std::min(kMaxRadiusPx, fx * r / std::max(p.z() - r, 0.05f)) + 1.0f;
  const int u0 = std::max(0, static_cast<int>(std::floor(u - r_px)));
  const int u1 = std::min(cam.width - 1, static_cast<int>(std::ceil(u + r_px)));
  const int v0 = std::max(0, static_cast<int>(std::floor(v - r_px)));
  const int v1 = std::min(cam.height - 1, static_cast<int>(std::ceil(v + r_px)));
  const float plane = n.dot(p), r2 = r * r;
  for (int y = v0; y <= v1; ++y) {
    auto* row = buffer.depth.ptr<float>(y);
    const float dy = (static_cast<float>(y) - cy) / fy;
    for (int x = u0; x <= u1; ++x) {
      const Eigen::Vector3f d((static_cast<float>(x) - cx) / fx, dy, 1.0f);
      const float denom = n.dot(d);
      if (std::abs(denom) < 1e-4f) continue;
      const float t = plane / denom;
      if (t <= 0.0f || t >= row[x]) continue;
      if ((t * d - p).squaredNorm() > r2) continue;
      row[x] = t;
      buffer.surfel[static_cast<std::size_t>(y * cam.width + x)] = index;
    }
  }
}

// Headlamp at the camera: cos / (1 + r^2) on grey-brown rock texture (linear intensity).
float shade(const NoiseTable& texture, const RenderConfig& config, const Eigen::Vector3f& world,
            float cos_incidence, float range_m) {
  const float n1 = texture(world.x() * 3.0f, world.y() * 3.0f, world.z() * 3.0f);
  const float n2 = texture(world.x() * 11.0f + 17.0f, world.y() * 11.0f, world.z() * 11.0f);
  const auto contrast = static_cast<float>(config.texture_contrast);
  const float albedo = 0.4f + 0.5f * contrast * (0.65f * n1 + 0.35f * n2 - 0.5f);
  const float light = 0.03f + 7.0f * cos_incidence / (1.0f + range_m * range_m);
  return albedo * light;
}

// Dust haze over range_m: the surface fades into the airlight.
float haze(float linear, float rho, float range_m) {
  if (rho <= 0.0f) return linear;
  const float transmission = dust_transmission(rho, range_m);
  return linear * transmission + kAirlight * rho * (1.0f - transmission);
}

cv::Vec3b tone(float linear, float noise) {
  const float value = 255.0f * std::pow(std::clamp(linear, 0.0f, 1.0f), 1.0f / 2.2f) + noise;
  auto channel = [value](float tint) {
    return static_cast<unsigned char>(std::clamp(value * tint, 0.0f, 255.0f));
  };
  return {channel(0.85f), channel(0.93f), channel(1.0f)};  // BGR: warm rock
}

}  // namespace

RenderedFrame render_scan_frame(const ScanScene& scene, const PinholeCamera& camera,
                                const RenderConfig& config, const NoiseTable& texture,
                                const Rigid3d& world_from_camera, std::uint64_t frame_index) {
  const Rigid3d camera_from_world = world_from_camera.inverse();
  const Eigen::Matrix3f rotation = camera_from_world.rotation().toRotationMatrix().cast<float>();
  const Eigen::Vector3f translation = camera_from_world.translation().cast<float>();
  SplatBuffer buffer{cv::Mat(camera.height, camera.width, CV_32FC1,
                             cv::Scalar(std::numeric_limits<float>::infinity())),
                     std::vector<int>(static_cast<std::size_t>(camera.width * camera.height), -1)};
  const auto far_m = static_cast<float>(config.depth.max_range_m + 0.5);
  for (std::size_t i = 0; i < scene.points.size(); ++i) {
    splat(camera, rotation * scene.points[i] + translation, rotation * scene.normals[i],
          scene.radius_m[i], far_m, static_cast<int>(i), buffer);
  }
  RenderedFrame frame{cv::Mat(camera.height, camera.width, CV_8UC3, cv::Scalar::all(0)),
                      cv::Mat::zeros(camera.height, camera.width, CV_32FC1),
                      cv::Mat::zeros(camera.height, camera.width, CV_32FC1)};
  const Eigen::Matrix3f world_rotation = rotation.transpose();
  const auto rho = static_cast<float>(config.dust_density);
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const std::size_t pixel = static_cast<std::size_t>(y * camera.width + x);
      const std::uint64_t key = frame_index * 1000003ULL + pixel;
      const float noise = 2.0f * gaussian_like(hash_key(config.seed, kColorNoise, key));
      const bool speck =
          rho > 0.0f && dust_speck(rho, unit_float(hash_key(config.seed, kDustSpeck, key)));
      const int surfel = buffer.surfel[pixel];
      if (surfel < 0) {  // no surface within range: dark, or the airlight of the dust
        const float air = haze(0.0f, rho, far_m);
        frame.rgb.at<cv::Vec3b>(y, x) =
            air > 0.0f ? tone(speck ? 0.5f * air + 0.5f * kAirlight + 0.1f : air, noise)
                       : cv::Vec3b::all(
                             static_cast<unsigned char>(std::clamp(4.0f + noise, 0.0f, 255.0f)));
        if (speck) {
          frame.depth_m.at<float>(y, x) =
              dust_speck_depth_m(unit_float(hash_key(config.seed, kDustDepth, key)));
        }
        continue;
      }
      const float z = buffer.depth.at<float>(y, x);
      const Eigen::Vector3f ray(static_cast<float>((x - camera.cx) / camera.fx),
                                static_cast<float>((y - camera.cy) / camera.fy), 1.0f);
      const Eigen::Vector3f hit = z * ray;
      const float range = hit.norm();
      const Eigen::Vector3f normal = rotation * scene.normals[static_cast<std::size_t>(surfel)];
      const float cos_incidence = std::abs(normal.dot(hit)) / range;
      const Eigen::Vector3f world = world_rotation * (hit - translation);
      float linear = haze(shade(texture, config, world, cos_incidence, range), rho, range);
      const DepthSensorConfig& sensor = config.depth;
      if (z >= sensor.min_range_m && z <= sensor.max_range_m)
        frame.ideal_depth_m.at<float>(y, x) = z;
      const double grazing =
          cos_incidence < sensor.grazing_cos ? 1.0 - cos_incidence / sensor.grazing_cos : 0.0;
      const double dust_drop = dust_dropout_per_m(config.dust_density, sensor.max_range_m) * z;
      float depth =
          sensor_depth(sensor, camera.fx, z, gaussian_like(hash_key(config.seed, kDepthNoise, key)),
                       unit_float(hash_key(config.seed, kDrop, key)),
                       (sensor.noise ? 0.002 + grazing : 0.0) + dust_drop);
      // A dust particle near the lens: a false near return and a bright speck.
      if (speck) {
        const float near = dust_speck_depth_m(unit_float(hash_key(config.seed, kDustDepth, key)));
        if (near < z) {
          depth = near;
          linear = 0.5f * linear + 0.5f * kAirlight + 0.1f;
        }
      }
      frame.depth_m.at<float>(y, x) = depth;
      frame.rgb.at<cv::Vec3b>(y, x) = tone(linear, noise);
    }
  }
  return frame;
}

}  // namespace minemap::sim
