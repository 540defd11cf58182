#include "minemap/sim/render.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include "minemap/core/error.hpp"
#include "minemap/core/fast_math.hpp"
#include "minemap/sim/random.hpp"

namespace minemap::sim {

namespace {

constexpr int kTileSize = 16;
constexpr double kCullRange_m = 30.0;
constexpr std::size_t kMaxLamps = 2;

enum Stream : std::uint64_t {
  kDropStream = 1,
  kDepthNoiseStream,
  kDustStream,
  kDustDepthStream,
  kColorNoiseStream,
  kTextureSeed,
};

// An obstacle near the camera, relative to the camera origin, for culling it
// against the view cones of image tiles.
struct CullShape {
  int obstacle = 0;
  Obstacle::Shape shape = Obstacle::Shape::kSphere;
  Eigen::Vector3d a, b;       // sphere / box centre, capsule ends (minus the origin)
  Eigen::Vector3d ex, ey;     // box: its horizontal axes scaled by the half extents
  double radius = 0.0;        // sphere and capsule; box: the vertical half extent
  double min_distance = 0.0;  // lower bound of the distance from the origin
};

// What every pixel of one frame shares: the pose, the start cells, nearby lamps
// and the obstacles near enough to be seen.
struct FrameContext {
  Eigen::Vector3d origin;
  Eigen::Matrix3d rotation;  // world_from_camera
  std::vector<int> start_cells;
  std::vector<Eigen::Vector3d> lamps;
  std::vector<CullShape> obstacles;
  Eigen::Vector3d headlamp, headlamp_axis;
};

CullShape cull_shape(const World& world, int index, const Eigen::Vector3d& origin) {
  const Obstacle& o = world.obstacles()[static_cast<std::size_t>(index)];
  CullShape s;
  s.obstacle = index;
  // A ramp lies inside its box, which is culled in its place.
  s.shape = o.shape == Obstacle::Shape::kRamp ? Obstacle::Shape::kBox : o.shape;
  s.a = o.a - origin;
  s.b = o.b - origin;
  s.radius = o.radius_m;
  const auto [lo, hi] = obstacle_bounds(o);
  const Eigen::Vector3d gap = (lo - origin).cwiseMax(origin - hi).cwiseMax(0.0);
  s.min_distance = gap.norm();
  if (s.shape == Obstacle::Shape::kBox) {
    const double ca = std::cos(o.yaw_rad), sa = std::sin(o.yaw_rad);
    s.ex = Eigen::Vector3d(ca, sa, 0.0) * o.b.x();
    s.ey = Eigen::Vector3d(-sa, ca, 0.0) * o.b.y();
    s.radius = o.b.z();
  }
  return s;
}

FrameContext frame_context(const World& world, const Rigid3d& world_from_camera) {
  FrameContext ctx;
  ctx.origin = world_from_camera.translation();
  ctx.rotation = world_from_camera.rotation_matrix();
  ctx.start_cells = world.cells_containing(ctx.origin);
  for (const Lamp& lamp : world.lamps()) {
    if ((lamp.position - ctx.origin).norm() < kCullRange_m) ctx.lamps.push_back(lamp.position);
  }
  // The nearest few lamps light what the camera sees; farther ones add little.
  std::sort(ctx.lamps.begin(), ctx.lamps.end(), [&](const auto& a, const auto& b) {
    return (a - ctx.origin).squaredNorm() < (b - ctx.origin).squaredNorm();
  });
  if (ctx.lamps.size() > kMaxLamps) ctx.lamps.resize(kMaxLamps);
  ctx.headlamp = ctx.origin + Eigen::Vector3d(0.0, 0.0, 0.3);
  ctx.headlamp_axis = ctx.rotation.col(2);
  for (const int i : world.obstacles_near(ctx.origin, kCullRange_m)) {
    ctx.obstacles.push_back(cull_shape(world, i, ctx.origin));
  }
  return ctx;
}

// Whether some point of the shape lies on the inner side of the plane through
// the origin with unit normal n.
bool reaches(const CullShape& s, const Eigen::Vector3d& n) {
  switch (s.shape) {
    case Obstacle::Shape::kSphere:
      return n.dot(s.a) + s.radius >= 0.0;
    case Obstacle::Shape::kCapsule:
      return std::max(n.dot(s.a), n.dot(s.b)) + s.radius >= 0.0;
    case Obstacle::Shape::kBox:
      return n.dot(s.a) + std::abs(n.dot(s.ex)) + std::abs(n.dot(s.ey)) +
                 std::abs(n.z()) * s.radius >=
             0.0;
    case Obstacle::Shape::kRamp:
      return true;  // culled as its box
  }
  return true;
}

// A rectangle of pixels [u0, u1) x [v0, v1).
struct Tile {
  int u0, u1, v0, v1;
  [[nodiscard]] int width() const { return u1 - u0; }
  [[nodiscard]] int size() const { return (u1 - u0) * (v1 - v0); }
};

struct PixelHit {
  Hit hit;
  Eigen::Vector3d direction;  // unit, world
  double z_per_t = 1.0;       // 1 / |(x/z, y/z, 1)|: depth = t * z_per_t
};

// Ray casts every pixel of the tile (row-major into hits): the roadway first,
// then only the obstacles inside the tile's view cone and nearer than its
// farthest roadway hit, so each ray tests a handful of candidates.
void trace_tile(const World& world, const PinholeCamera& camera, const FrameContext& ctx,
                const Tile& tile, std::vector<PixelHit>& hits, std::vector<int>& candidates) {
  hits.resize(static_cast<std::size_t>(tile.size()));
  double t_max = 0.0;
  std::array<double, kTileSize> xs{};
  for (int u = tile.u0; u < tile.u1; ++u) {
    xs[static_cast<std::size_t>(u - tile.u0)] = (u - camera.cx) / camera.fx;
  }
  std::size_t i = 0;
  for (int v = tile.v0; v < tile.v1; ++v) {
    const double y = (v - camera.cy) / camera.fy;
    for (int u = tile.u0; u < tile.u1; ++u, ++i) {
      PixelHit& px = hits[i];
      const Eigen::Vector3d ray(xs[static_cast<std::size_t>(u - tile.u0)], y, 1.0);
      px.z_per_t = 1.0 / ray.norm();
      px.direction = ctx.rotation * (ray * px.z_per_t);
      px.hit = world.cast_roadway(ctx.origin, px.direction, ctx.start_cells);
      if (px.hit.valid()) t_max = std::max(t_max, px.hit.t);
    }
  }
  // The cone's side planes through the pixel edges (half a pixel of margin), unit normals inside.
  const double xl = (tile.u0 - 1.0 - camera.cx) / camera.fx, xr = (tile.u1 - camera.cx) / camera.fx;
  const double yt = (tile.v0 - 1.0 - camera.cy) / camera.fy, yb = (tile.v1 - camera.cy) / camera.fy;
  const std::array<Eigen::Vector3d, 4> planes = {
      (ctx.rotation * Eigen::Vector3d(1.0, 0.0, -xl)).normalized(),
      (ctx.rotation * Eigen::Vector3d(-1.0, 0.0, xr)).normalized(),
      (ctx.rotation * Eigen::Vector3d(0.0, 1.0, -yt)).normalized(),
      (ctx.rotation * Eigen::Vector3d(0.0, -1.0, yb)).normalized()};
  candidates.clear();
  for (std::size_t k = 0; k < ctx.obstacles.size(); ++k) {
    const CullShape& s = ctx.obstacles[k];
    if (s.min_distance > t_max + 1e-6) continue;
    if (std::all_of(planes.begin(), planes.end(), [&](const auto& n) { return reaches(s, n); })) {
      candidates.push_back(s.obstacle);
    }
  }
  if (candidates.empty()) return;
  for (PixelHit& px : hits) {
    if (!px.hit.valid()) continue;
    for (const int c : candidates) world.cast_obstacle(c, ctx.origin, px.direction, px.hit);
  }
}

struct Surface {
  Eigen::Vector3f albedo;
  bool coal = false;
};

Eigen::Vector3f base_albedo(Material m) {
  switch (m) {
    case Material::kRock:
      return {0.30f, 0.28f, 0.25f};
    case Material::kCoal:
      return {0.06f, 0.06f, 0.07f};
    case Material::kFloor:
      return {0.22f, 0.19f, 0.16f};
    case Material::kSteel:
      return {0.40f, 0.38f, 0.36f};
    case Material::kPipe:
      return {0.55f, 0.48f, 0.12f};
    case Material::kCable:
      return {0.03f, 0.03f, 0.03f};
    case Material::kEquipment:
      return {0.65f, 0.35f, 0.08f};
    case Material::kRockPile:
      return {0.34f, 0.31f, 0.27f};
  }
  return {0.3f, 0.3f, 0.3f};
}

// Rock with a wavy coal seam on the walls, every surface with two octaves of noise.
Surface surface(const Hit& hit, const Eigen::Vector3d& p, double contrast,
                const NoiseTable& noise) {
  Surface s{base_albedo(hit.material)};
  const auto x = static_cast<float>(p.x()), y = static_cast<float>(p.y()),
             z = static_cast<float>(p.z());
  const float c = static_cast<float>(contrast);
  if (hit.material == Material::kRock && std::abs(hit.normal.z()) < 0.5) {
    const float lo = 0.8f + 0.4f * noise(x * 0.08f, y * 0.08f, 0.0f);
    if (z > lo && z < lo + 1.6f) {
      s.albedo = (1.0f - c) * s.albedo + c * base_albedo(Material::kCoal);
      s.coal = c > 0.5f;
    }
  }
  const float tex = 0.65f * noise(x * 1.7f, y * 1.7f, z * 1.7f) +
                    0.35f * noise(x * 7.0f + 17.0f, y * 7.0f + 29.0f, z * 7.0f);
  s.albedo *= 1.0f + c * 1.4f * (tex - 0.5f);
  return s;
}

float irradiance(Lighting lighting, const FrameContext& ctx, const Eigen::Vector3d& p,
                 const Eigen::Vector3d& n) {
  // power cos / (r^2 + 0.25) from a point lamp: l from p to the lamp, r = |l|,
  // inv = 1 / (r (r^2 + 0.25)): one division per lamp.
  auto lamp = [&](const Eigen::Vector3d& l, double inv, double power) {
    return power * std::max(0.0, n.dot(l)) * inv;
  };
  auto roof_lamp = [&](const Eigen::Vector3d& at, double power) {
    const Eigen::Vector3d l = at - p;
    const double r2 = l.squaredNorm();
    return lamp(l, 1.0 / (std::sqrt(r2) * (r2 + 0.25)), power);
  };
  // A headlamp cone: bright spot, dim spill, 1/r^2 fall-off.
  auto headlamp = [&](double power) {
    const Eigen::Vector3d l = ctx.headlamp - p;
    const double r2 = l.squaredNorm(), q = r2 + 0.25;
    const double inv = 1.0 / (std::sqrt(r2) * q);
    const double cos_axis = -l.dot(ctx.headlamp_axis) * (q * inv);
    const double spot = std::clamp((cos_axis - 0.87) * (1.0 / (0.98 - 0.87)), 0.0, 1.0);
    return lamp(l, inv, power * (0.08 + 0.92 * spot * spot * (3.0 - 2.0 * spot)));
  };
  double e = 0.0;
  switch (lighting) {
    case Lighting::kLit:
      e = 0.12 + headlamp(1.5);
      for (const Eigen::Vector3d& at : ctx.lamps) e += roof_lamp(at, 4.0);
      break;
    case Lighting::kUneven:
      e = 0.01 + headlamp(14.0);
      break;
    case Lighting::kDark:
      e = 0.002 + headlamp(1.2);
      break;
  }
  return static_cast<float>(e);
}

std::string num(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

}  // namespace

void RenderConfig::validate() const {
  if (!(dust_density >= 0.0 && dust_density <= 1.0)) {
    throw InputError("sim: dust density " + num(dust_density) + " outside [0, 1]");
  }
  if (!(texture_contrast >= 0.0 && texture_contrast <= 1.0)) {
    throw InputError("sim: texture contrast " + num(texture_contrast) + " outside [0, 1]");
  }
  if (motion_blur_samples < 1 || motion_blur_samples > 16) {
    throw InputError("sim: motion blur samples " + std::to_string(motion_blur_samples) +
                     " outside [1, 16]");
  }
  if (!(color_readout_s >= 0.0 && color_readout_s < 1.0)) {
    throw InputError("sim: colour readout " + num(color_readout_s) + " s outside [0, 1)");
  }
  if (!(depth_delay_s >= 0.0 && depth_delay_s < 1.0)) {
    throw InputError("sim: depth delay " + num(depth_delay_s) + " s outside [0, 1)");
  }
  if (!(depth.max_range_m > depth.min_range_m && depth.min_range_m >= 0.0)) {
    throw InputError("sim: depth range [" + num(depth.min_range_m) + ", " + num(depth.max_range_m) +
                     "] m is empty");
  }
}

double depth_sigma_m(const DepthSensorConfig& sensor, double focal_px, double z_m) {
  const double q = sensor.subpixel_levels > 0 ? 1.0 / sensor.subpixel_levels : 0.0;
  const double sigma_d =
      std::sqrt(sensor.disparity_noise_px * sensor.disparity_noise_px + q * q / 12.0);
  return z_m * z_m * sigma_d / (focal_px * sensor.baseline_m);
}

float sensor_depth(const DepthSensorConfig& sensor, double focal_px, double z_m, float gaussian,
                   float uniform_drop, double drop_probability) {
  if (z_m < sensor.min_range_m || z_m > sensor.max_range_m) return 0.0f;
  if (uniform_drop < drop_probability) return 0.0f;
  if (!sensor.noise) return static_cast<float>(z_m);
  const double fb = focal_px * sensor.baseline_m;
  const double disparity = fb / z_m + sensor.disparity_noise_px * gaussian;
  double z = 0.0;
  if (sensor.subpixel_levels > 0) {  // the disparity quantized to steps / levels
    const double steps = fast_round(disparity * sensor.subpixel_levels);
    if (steps <= 0.0) return 0.0f;
    z = fb * sensor.subpixel_levels / steps;
  } else {
    if (disparity <= 0.0) return 0.0f;
    z = fb / disparity;
  }
  return z > sensor.max_range_m ? 0.0f : static_cast<float>(z);
}

Renderer::Renderer(PinholeCamera camera, RenderConfig config)
    : camera_(camera), config_(config), texture_(mix64(config.seed ^ kTextureSeed)) {
  camera_.validate();
  config_.validate();
}

namespace {

// Linear intensity [0, 1] to an 8-bit sRGB-like value and the sensor noise
// sigma there (read noise plus shot noise), by table.
class ToneTable {
 public:
  explicit ToneTable(float read_noise) {
    for (std::size_t i = 0; i < kSize; ++i) {
      value_[i] = 255.0f * std::pow(static_cast<float>(i) / (kSize - 1), 1.0f / 2.2f);
      sigma_[i] = read_noise + 0.06f * std::sqrt(value_[i]);
    }
  }
  [[nodiscard]] std::size_t index(float linear) const {
    return static_cast<std::size_t>(std::clamp(linear, 0.0f, 1.0f) * (kSize - 1) + 0.5f);
  }
  [[nodiscard]] float value(std::size_t i) const { return value_[i]; }
  [[nodiscard]] float sigma(std::size_t i) const { return sigma_[i]; }

 private:
  static constexpr std::size_t kSize = 4096;
  std::array<float, kSize> value_{}, sigma_{};
};

float read_noise(Lighting lighting) {
  switch (lighting) {
    case Lighting::kLit:
      return 1.5f;
    case Lighting::kUneven:
      return 2.0f;
    case Lighting::kDark:
      return 6.0f;
  }
  return 2.0f;
}

float airlight(Lighting lighting) {
  switch (lighting) {
    case Lighting::kLit:
      return 0.35f;
    case Lighting::kUneven:
      return 0.22f;
    case Lighting::kDark:
      return 0.05f;
  }
  return 0.2f;
}

// Zero-mean, unit-variance noise from 20 bits: two 10-bit uniforms summed.
float triangular_noise(std::uint64_t bits) {
  const auto a = static_cast<float>(bits & 0x3ffu), b = static_cast<float>((bits >> 10) & 0x3ffu);
  return (a + b - 1023.0f) * (2.4494897f / 1024.0f);  // variance of the sum is 2/12
}

std::uint64_t frame_key(std::uint64_t seed, std::uint64_t frame_index) {
  return hash_key(seed, 0xf4a3e, frame_index);
}

// One mix per draw: streams differ in the high bits, pixels (< 2^40) in the low ones.
std::uint64_t pixel_draw(std::uint64_t frame_key, std::uint64_t stream, std::uint64_t pixel) {
  return mix64(frame_key ^ (stream << 40) ^ pixel);
}

struct Shader {
  const World& world;
  const PinholeCamera& camera;
  const RenderConfig& config;
  const FrameContext& ctx;
  const NoiseTable& texture;
  std::uint64_t frame_key;
  double inv_grazing_cos = 1.0 / config.depth.grazing_cos;
  double dust_drop_per_m = dust_dropout_per_m(config.dust_density, config.depth.max_range_m);

  [[nodiscard]] std::uint64_t draw(Stream stream, std::uint64_t pixel) const {
    return pixel_draw(frame_key, stream, pixel);
  }

  [[nodiscard]] double drop_probability(const PixelHit& px, bool coal, double z) const {
    const DepthSensorConfig& s = config.depth;
    const double cos_inc = std::abs(px.hit.normal.dot(px.direction));
    double p = 0.002;
    if (cos_inc < s.grazing_cos) p += 1.0 - cos_inc * inv_grazing_cos;
    if (px.hit.material == Material::kSteel || px.hit.material == Material::kEquipment) {
      p += s.specular_dropout;
    }
    if (px.hit.material == Material::kCable) p += s.dark_dropout;
    if (coal) p += 0.5 * s.dark_dropout;
    return p + dust_drop_per_m * z;
  }

  // Linear RGB of one pixel; with depth, also the sensor and ideal depth.
  void pixel(const PixelHit& px, int u, int v, bool with_depth, Eigen::Vector3f& color,
             float* ideal, float* depth) const {
    const auto index = static_cast<std::uint64_t>(v) * static_cast<std::uint64_t>(camera.width) +
                       static_cast<std::uint64_t>(u);
    if (!px.hit.valid()) {
      color.setZero();
      if (with_depth) *ideal = *depth = 0.0f;
      return;
    }
    const Eigen::Vector3d p = ctx.origin + px.hit.t * px.direction;
    const Surface s = surface(px.hit, p, config.texture_contrast, texture);
    const float gain = config.lighting == Lighting::kDark ? 0.5f : 1.0f;
    color = s.albedo * (irradiance(config.lighting, ctx, p, px.hit.normal) * gain);
    const auto rho = static_cast<float>(config.dust_density);
    if (rho > 0.0f) {
      const float transmission = dust_transmission(rho, static_cast<float>(px.hit.t));
      color = color * transmission + Eigen::Vector3f(1.0f, 0.95f, 0.85f) *
                                         (airlight(config.lighting) * rho * (1.0f - transmission));
    }
    if (!with_depth) return;
    const double z = px.hit.t * px.z_per_t;
    *ideal = static_cast<float>(z);
    *depth = sensor_depth(config.depth, camera.fx, z, gaussian_like(draw(kDepthNoiseStream, index)),
                          unit_float(draw(kDropStream, index)), drop_probability(px, s.coal, z));
    // Dust particles near the lens: a false near return and a bright speck.
    if (rho > 0.0f && dust_speck(rho, unit_float(draw(kDustStream, index)))) {
      const float near = dust_speck_depth_m(unit_float(draw(kDustDepthStream, index)));
      if (near < z) {
        *depth = near;
        color = 0.5f * color + Eigen::Vector3f::Constant(0.5f * airlight(config.lighting) + 0.1f);
      }
    }
  }
};

}  // namespace

namespace {

// The image's tiles, row-major.
std::vector<Tile> tiles(const PinholeCamera& camera) {
  std::vector<Tile> out;
  for (int v = 0; v < camera.height; v += kTileSize) {
    for (int u = 0; u < camera.width; u += kTileSize) {
      out.push_back(
          {u, std::min(u + kTileSize, camera.width), v, std::min(v + kTileSize, camera.height)});
    }
  }
  return out;
}

// Parallel over tiles; body(tile, hits, candidates) gets per-task scratch buffers.
template <typename Body>
void for_each_tile(const PinholeCamera& camera, Body&& body) {
  const std::vector<Tile> all = tiles(camera);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, all.size(), 4), [&](const auto& range) {
    std::vector<PixelHit> hits;
    std::vector<int> candidates;
    for (std::size_t i = range.begin(); i < range.end(); ++i) body(all[i], hits, candidates);
  });
}

}  // namespace

namespace {

// What one frame is exposed at: contexts[k][r] is motion-blur sample k's frame context for
// row r when per_row (a rolling shutter), else contexts[k][0] holds for every row.
struct Exposure {
  std::vector<std::vector<FrameContext>> contexts;
  bool per_row = false;
  [[nodiscard]] const FrameContext& at(std::size_t k, int v) const {
    return contexts[k][per_row ? static_cast<std::size_t>(v) : 0];
  }
};

struct FrameShading {
  const World& world;
  const PinholeCamera& camera;
  const RenderConfig& config;
  const NoiseTable& texture;
  std::uint64_t key;
};

// Traces and shades sample k over the tile (per row with a rolling shutter); k == 0 also
// writes the depth images.
void shade_sample(const FrameShading& f, const Exposure& exposure, std::size_t k, const Tile& tile,
                  std::vector<PixelHit>& hits, std::vector<int>& candidates, RenderedFrame& frame,
                  Eigen::Vector3f* sum) {
  const int bands = exposure.per_row ? tile.v1 - tile.v0 : 1;
  for (int b = 0; b < bands; ++b) {
    const Tile part =
        exposure.per_row ? Tile{tile.u0, tile.u1, tile.v0 + b, tile.v0 + b + 1} : tile;
    const FrameContext& ctx = exposure.at(k, part.v0);
    trace_tile(f.world, f.camera, ctx, part, hits, candidates);
    const Shader shader{f.world, f.camera, f.config, ctx, f.texture, f.key};
    std::size_t i = 0, s = static_cast<std::size_t>((part.v0 - tile.v0) * tile.width());
    for (int v = part.v0; v < part.v1; ++v) {
      auto* depth = frame.depth_m.ptr<float>(v);
      auto* ideal = frame.ideal_depth_m.ptr<float>(v);
      for (int u = part.u0; u < part.u1; ++u, ++i, ++s) {
        Eigen::Vector3f color;
        shader.pixel(hits[i], u, v, k == 0, color, ideal + u, depth + u);
        sum[s] = k == 0 ? color : Eigen::Vector3f(sum[s] + color);
      }
    }
  }
}

RenderedFrame render_exposure(const FrameShading& f, const Exposure& exposure) {
  const std::size_t samples = exposure.contexts.size();
  RenderedFrame frame;
  frame.rgb.create(f.camera.height, f.camera.width, CV_8UC3);
  frame.depth_m.create(f.camera.height, f.camera.width, CV_32FC1);
  frame.ideal_depth_m.create(f.camera.height, f.camera.width, CV_32FC1);
  const ToneTable tone(read_noise(f.config.lighting));
  for_each_tile(f.camera, [&](const Tile& tile, auto& hits, auto& candidates) {
    std::array<Eigen::Vector3f, kTileSize * kTileSize> sum;
    for (std::size_t k = 0; k < samples; ++k) {
      shade_sample(f, exposure, k, tile, hits, candidates, frame, sum.data());
    }
    std::size_t i = 0;
    for (int v = tile.v0; v < tile.v1; ++v) {
      auto* rgb = frame.rgb.ptr<cv::Vec3b>(v);
      for (int u = tile.u0; u < tile.u1; ++u, ++i) {
        const Eigen::Vector3f mean = sum[i] / static_cast<float>(samples);
        const std::uint64_t noise =
            pixel_draw(f.key, kColorNoiseStream, static_cast<std::uint64_t>(v) * 65536u + u);
        for (int c = 0; c < 3; ++c) {
          const std::size_t t = tone.index(mean[c]);
          const float noisy = tone.value(t) + tone.sigma(t) * triangular_noise(noise >> (20 * c));
          rgb[u][2 - c] = static_cast<std::uint8_t>(std::clamp(noisy + 0.5f, 0.0f, 255.0f));
        }
      }
    }
  });
  return frame;
}

}  // namespace

RenderedFrame Renderer::render(const World& world, const Rigid3d& world_from_camera,
                               std::uint64_t frame_index,
                               const Rigid3d* previous_world_from_camera) const {
  const int samples = previous_world_from_camera ? config_.motion_blur_samples : 1;
  Exposure exposure;
  for (int k = 0; k < samples; ++k) {
    const Rigid3d pose =
        k == 0 ? world_from_camera
               : interpolate(world_from_camera, *previous_world_from_camera, 0.5 * k / samples);
    exposure.contexts.push_back({frame_context(world, pose)});
  }
  return render_exposure({world, camera_, config_, texture_, frame_key(config_.seed, frame_index)},
                         exposure);
}

RenderedFrame Renderer::render(const World& world, const PoseAt& pose_at, std::uint64_t frame_index,
                               double frame_interval_s) const {
  const bool rolling = config_.color_readout_s > 0.0;
  if (!rolling && config_.depth_delay_s == 0.0) {
    const Rigid3d previous = pose_at(-frame_interval_s);
    return render(world, pose_at(0.0), frame_index, frame_interval_s > 0.0 ? &previous : nullptr);
  }
  const int samples = frame_interval_s > 0.0 ? config_.motion_blur_samples : 1;
  const int rows = rolling ? camera_.height : 1;
  Exposure colour{{}, rolling};
  for (int k = 0; k < samples; ++k) {
    std::vector<FrameContext>& row_contexts = colour.contexts.emplace_back();
    for (int v = 0; v < rows; ++v) {
      const double row_s =
          rolling ? (v - 0.5 * camera_.height) / camera_.height * config_.color_readout_s : 0.0;
      row_contexts.push_back(
          frame_context(world, pose_at(row_s - 0.5 * k / samples * frame_interval_s)));
    }
  }
  const FrameShading shading{world, camera_, config_, texture_,
                             frame_key(config_.seed, frame_index)};
  RenderedFrame frame = render_exposure(shading, colour);
  // Depth is a global-shutter image of its own time; its noise draws are the frame's, as
  // when it is taken with the colour image.
  const RenderedFrame depth =
      render_exposure(shading, {{{frame_context(world, pose_at(config_.depth_delay_s))}}, false});
  frame.depth_m = depth.depth_m;
  frame.ideal_depth_m = depth.ideal_depth_m;
  return frame;
}

namespace {

// The IR projector's dot brightness at a world point (0 between the dots).
float ir_dot(const Rigid3d& projector_from_world, std::uint64_t pattern_seed,
             const Eigen::Vector3d& point) {
  const Eigen::Vector3d q = projector_from_world * point;
  if (q.z() <= 0.1) return 0.0f;
  const double a = 700.0 * q.x() / q.z(), b = 700.0 * q.y() / q.z();
  const double fa = std::floor(a), fb = std::floor(b);
  const std::uint64_t h =
      hash_key(pattern_seed, static_cast<std::uint64_t>(static_cast<std::int64_t>(fa)),
               static_cast<std::uint64_t>(static_cast<std::int64_t>(fb)));
  const double da = a - fa - (0.2 + 0.6 * unit_float(mix64(h))),
               db = b - fb - (0.2 + 0.6 * unit_float(mix64(h + 1)));
  if (unit_float(h) < 0.15 && da * da + db * db < 0.09) {
    return static_cast<float>(3.0 / q.squaredNorm());
  }
  return 0.0f;
}

}  // namespace

cv::Mat Renderer::render_mono(const World& world, const PinholeCamera& camera,
                              const Rigid3d& world_from_camera, const Rigid3d& world_from_projector,
                              bool ir_dots, std::uint64_t frame_index, std::uint64_t stream) const {
  const FrameContext ctx = frame_context(world, world_from_camera);
  const Rigid3d projector_from_world = world_from_projector.inverse();
  const std::uint64_t pattern_seed = mix64(config_.seed ^ 0xd075ULL);
  cv::Mat image(camera.height, camera.width, CV_8UC1);
  const ToneTable tone(read_noise(config_.lighting));
  const std::uint64_t key = frame_key(config_.seed, frame_index);
  const Shader shader{world, camera, config_, ctx, texture_, key};
  for_each_tile(camera, [&](const Tile& tile, auto& hits, auto& candidates) {
    trace_tile(world, camera, ctx, tile, hits, candidates);
    std::size_t i = 0;
    for (int v = tile.v0; v < tile.v1; ++v) {
      auto* row = image.ptr<std::uint8_t>(v);
      for (int u = tile.u0; u < tile.u1; ++u, ++i) {
        const PixelHit& px = hits[i];
        Eigen::Vector3f color;
        shader.pixel(px, u, v, false, color, nullptr, nullptr);
        float grey = color.mean();
        if (ir_dots && px.hit.valid()) {
          grey += ir_dot(projector_from_world, pattern_seed, ctx.origin + px.hit.t * px.direction);
        }
        const std::size_t t = tone.index(grey);
        const float value = tone.value(t), sigma = tone.sigma(t);
        const std::uint64_t noise =
            pixel_draw(key, stream, static_cast<std::uint64_t>(v) * 65536u + u);
        row[u] = static_cast<std::uint8_t>(
            std::clamp(value + sigma * gaussian_like(noise) + 0.5f, 0.0f, 255.0f));
      }
    }
  });
  return image;
}

}  // namespace minemap::sim
