#pragma once
// A simulated recording on disk: the TUM RGB-D layout (rgb/, depth/, rgb.txt,
// depth.txt, groundtruth.txt), the rig file, metadata.json, optional rectified
// stereo folders (left/, right/) and the ground-truth occupancy grid.

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "minemap/sim/render.hpp"
#include "minemap/sim/rig.hpp"
#include "minemap/sim/roadway.hpp"

namespace minemap::sim {

struct RecordingConfig {
  std::string preset = "custom";  // recorded in the metadata
  RoadwayConfig roadway;
  // motion.seed is replaced by motion_seed, or by the world's seed without it: the same world
  // driven again with another sway, bounce and wobble (a second pass for localization).
  RigMotionConfig motion;
  std::optional<std::uint64_t> motion_seed;
  RenderConfig render;
  bool stereo = false;                  // left/ and right/ mono images
  bool ir_pattern = false;              // the IR dot projector on the stereo images
  double occupancy_resolution_m = 0.0;  // > 0: occupancy.mmocc at this resolution
};

struct RecordingSummary {
  std::size_t frames = 0;
  double duration_s = 0.0;
  double path_length_m = 0.0;
  double render_seconds = 0.0;  // wall time spent rendering and writing frames
};

// The roadway's generator config as metadata.json records it ("roadway_config"), and read
// back from a recording folder: the same config generates the same world, which is how a
// run on a simulated recording gets its exact ground truth. nullopt when the folder has no
// such metadata (not a minemap sim roadway); InputError when it is malformed.
[[nodiscard]] nlohmann::json roadway_config_json(const RoadwayConfig& config);
[[nodiscard]] std::optional<RoadwayConfig> recorded_roadway_config(
    const std::filesystem::path& recording);

// Refuses (InputError) a folder that exists and is not empty unless overwrite;
// with overwrite, clears the folders a recording writes.
void prepare_output_folder(const std::filesystem::path& out, bool overwrite);

// Generates the roadway and trajectory from the config and writes everything.
RecordingSummary write_recording(const std::filesystem::path& out, const RecordingConfig& config);

// One frame's images; left and right stay empty without stereo.
struct FrameImages {
  cv::Mat rgb;      // CV_8UC3, BGR
  cv::Mat depth_m;  // CV_32FC1, 0 = no return
  cv::Mat left, right;
};
// Renders frame i; called concurrently for different frames.
using FrameRenderFn = std::function<FrameImages(std::size_t frame)>;

// When the images of a frame were taken, as RenderConfig has it: the colour camera's
// rolling-shutter readout, and the delay of the depth image (and the stereo pair) after
// the colour image's time stamp.
struct SensorTiming {
  double color_readout_s = 0.0;
  double depth_delay_s = 0.0;
};

// Renders every pose of the trajectory (in parallel) and writes the TUM layout,
// groundtruth.txt and camera.yaml (the OAK rig, with timing's readout, and
// depth_synchronized unless there is a depth delay; depth.txt, left.txt and right.txt
// stamped that delay after rgb.txt); metadata is the caller's.
RecordingSummary write_frame_sequence(const std::filesystem::path& out,
                                      const Trajectory& trajectory, bool stereo,
                                      const FrameRenderFn& render, const SensorTiming& timing = {});

// The frames of a given world and trajectory (used by write_recording and the
// real-mine mode); metadata is the caller's. motion is the pose at any time (rig_motion),
// needed for a rolling shutter or depth delay (config.render); without one the trajectory
// is interpolated (and extrapolated by its end segments).
RecordingSummary write_frames(const std::filesystem::path& out, const World& world,
                              const Trajectory& trajectory, const RecordingConfig& config,
                              const RigMotion& motion = {});

}  // namespace minemap::sim
