#pragma once
// The camera/rig configuration file (YAML or JSON, see docs/camera-config.md):
// the depth camera, an optional separate RGB camera with its extrinsic, the depth
// scale, and an optional rectified stereo pair.

#include <filesystem>
#include <optional>
#include <string_view>

#include "minemap/geometry/camera.hpp"
#include "minemap/geometry/rigid3.hpp"

namespace minemap::io {

struct StereoPair {
  PinholeCamera left;
  PinholeCamera right;
  Rigid3d right_from_left;  // baseline = |translation|
};

struct RigConfig {
  PinholeCamera depth_camera;               // the camera the depth image is in
  std::optional<PinholeCamera> rgb_camera;  // absent: RGB is registered to depth
  Rigid3d rgb_from_depth;                   // used only with rgb_camera
  double depth_scale = 5000.0;              // PNG units per metre
  std::optional<StereoPair> stereo;
  // Rolling shutter of the colour image: time from the first row's exposure to the last's,
  // seconds (0: global shutter).
  double color_readout_s = 0.0;
  // Depth and colour exposed together (minemap sim, OAK-D), or apart: the Kinect of TUM fr1
  // takes depth up to 17 ms from colour, so SLAM trusts its depth less (slam::stereo_weight_for).
  bool depth_synchronized = true;

  // The camera whose pixels the RGB image holds.
  [[nodiscard]] const PinholeCamera& color_camera() const {
    return rgb_camera ? *rgb_camera : depth_camera;
  }
};

// TUM Freiburg-1 (fx 517.3, fy 516.5, cx 318.6, cy 255.3, depth scale 5000, with
// TUM's published distortion), depth registered to RGB; the Kinect's colour camera is a
// rolling shutter, readout kTumFreiburg1ReadoutS (docs/slam.md, "Rolling shutter"), and its
// depth is not synchronized with colour.
inline constexpr double kTumFreiburg1ReadoutS = 0.024;
[[nodiscard]] RigConfig tum_freiburg1_rig();

// The cameras known by name: "tum-fr1" (tum_freiburg1_rig). nullopt for any other name.
[[nodiscard]] std::optional<RigConfig> named_rig(std::string_view name);
inline constexpr std::string_view kRigNames = "tum-fr1";

// By extension: .yaml/.yml or .json. Throws InputError naming the file and key.
[[nodiscard]] RigConfig read_rig_config(const std::filesystem::path& file);
void write_rig_config(const std::filesystem::path& file, const RigConfig& rig);

}  // namespace minemap::io
