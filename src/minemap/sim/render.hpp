#pragma once
// Renders what an OAK-D Pro-like RGB-D camera sees in a simulated world: ideal
// depth by ray casting, then the sensor model (stereo depth noise growing with
// z^2, disparity quantization, dropouts, range limits), lighting, procedural
// rock and coal texture, dust (false near returns, haze) and image noise.
// Every random draw is a hash of (seed, frame, pixel), so renders are
// deterministic for any thread count.

#include <cmath>
#include <cstdint>
#include <functional>
#include <opencv2/core.hpp>
#include <vector>

#include "minemap/geometry/camera.hpp"
#include "minemap/geometry/rigid3.hpp"
#include "minemap/sim/random.hpp"
#include "minemap/sim/world.hpp"

namespace minemap::sim {

enum class Lighting { kLit, kUneven, kDark };

// Depth sensor model (defaults like an OAK-D Pro at 640 px: 75 mm baseline).
struct DepthSensorConfig {
  double baseline_m = 0.075;
  double disparity_noise_px = 0.08;  // sigma of the matched disparity
  int subpixel_levels = 8;           // disparity quantized to 1/levels px; 0: none
  double min_range_m = 0.2;
  double max_range_m = 9.0;
  double grazing_cos = 0.2;        // dropouts rise below this |cos(incidence)|
  double specular_dropout = 0.25;  // on steel and equipment
  double dark_dropout = 0.4;       // on black cable and coal, scaled by darkness
  bool noise = true;               // false: ideal depth within the range limits
};

struct RenderConfig {
  std::uint64_t seed = 7;
  Lighting lighting = Lighting::kLit;
  double dust_density = 0.0;      // 0..1
  double texture_contrast = 1.0;  // 0 (textureless) .. 1
  // > 1: RGB averaged over poses spanning the second half of the frame interval.
  int motion_blur_samples = 1;
  DepthSensorConfig depth;
  // Rolling shutter of the colour image: row v is exposed (v - rows/2)/rows x color_readout_s
  // after the frame's time stamp, each row at its own pose (0: global shutter). Used by the
  // render of a moving camera (PoseAt); depth stays a global-shutter image.
  double color_readout_s = 0.0;
  // The depth image is taken this long after the colour image, at the pose of that time
  // (0: with it, as an OAK-D's; TUM fr1's Kinect: up to 17 ms). Used as color_readout_s is.
  double depth_delay_s = 0.0;
  // Throws InputError naming the value at fault.
  void validate() const;
};

struct RenderedFrame {
  cv::Mat rgb;            // CV_8UC3, BGR
  cv::Mat depth_m;        // CV_32FC1, the sensor's output, 0 = no return
  cv::Mat ideal_depth_m;  // CV_32FC1, exact z of the first surface (0: none)
};

class Renderer {
 public:
  Renderer(PinholeCamera camera, RenderConfig config);

  [[nodiscard]] const PinholeCamera& camera() const { return camera_; }
  [[nodiscard]] const RenderConfig& config() const { return config_; }

  // previous_world_from_camera (the pose one frame earlier) is used only for motion blur.
  [[nodiscard]] RenderedFrame render(const World& world, const Rigid3d& world_from_camera,
                                     std::uint64_t frame_index,
                                     const Rigid3d* previous_world_from_camera = nullptr) const;

  // The camera's pose world_from_camera dt seconds after the frame's time stamp.
  using PoseAt = std::function<Rigid3d(double dt_s)>;
  // A frame of a moving camera: colour rows at their rolling-shutter times (one pose per
  // row), depth and ideal depth at depth_delay_s; motion blur, when frame_interval_s > 0,
  // as above (samples over the second half of the interval before each row's time). With
  // color_readout_s = depth_delay_s = 0 it is render(pose_at(0), pose_at(-interval)).
  [[nodiscard]] RenderedFrame render(const World& world, const PoseAt& pose_at,
                                     std::uint64_t frame_index, double frame_interval_s) const;

  // A grey image of the world (a rectified stereo camera), with the IR dot
  // pattern projected from projector_world when ir_dots is set.
  [[nodiscard]] cv::Mat render_mono(const World& world, const PinholeCamera& camera,
                                    const Rigid3d& world_from_camera,
                                    const Rigid3d& world_from_projector, bool ir_dots,
                                    std::uint64_t frame_index, std::uint64_t stream) const;

 private:
  PinholeCamera camera_;
  RenderConfig config_;
  NoiseTable texture_;
};

// The sensor's depth for one true depth (exposed for the noise-model tests):
// 0 for a dropout, else the z^2-growing, quantized stereo depth.
[[nodiscard]] float sensor_depth(const DepthSensorConfig& sensor, double focal_px, double z_m,
                                 float gaussian, float uniform_drop, double drop_probability);

// The dust model (density rho in 0..1) of both renderers, the roadway's and the scan's:
// the light that survives range_m of dusty air (the rest is airlight),
[[nodiscard]] inline float dust_transmission(float rho, float range_m) {
  return std::exp(-0.12f * rho * range_m);
}
// the added depth dropout probability per metre of depth,
[[nodiscard]] inline double dust_dropout_per_m(double rho, double max_range_m) {
  return 0.3 * rho / max_range_m;
}
// whether a particle near the lens covers the pixel (u uniform in [0, 1)),
[[nodiscard]] inline bool dust_speck(float rho, float u) { return u < 0.04f * rho; }
// and the particle's false depth (u uniform in [0, 1)).
[[nodiscard]] inline float dust_speck_depth_m(float u) { return 0.3f + 1.7f * u; }

// Standard deviation of sensor_depth around z (no quantization of the PNG).
[[nodiscard]] double depth_sigma_m(const DepthSensorConfig& sensor, double focal_px, double z_m);

}  // namespace minemap::sim
