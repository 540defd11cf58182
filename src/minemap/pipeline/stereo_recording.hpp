#pragma once
// The depth stage of a stereo recording: rectified left/right images to the TUM RGB-D layout
// (the rectified left image as colour, depth from our SGM with the left-right check), with
// the depth camera written beside them as camera.yaml. `minemap depth stereo` and `minemap
// run --stereo` both run it.

#include <filesystem>

#include "minemap/depth/depth_stream.hpp"
#include "minemap/io/camera_config.hpp"

namespace minemap::pipeline {

struct StereoRecordingConfig {
  std::filesystem::path left, right;  // image folders
  std::filesystem::path times;        // optional time list of the left images
  double fps = 30.0;                  // without times or time-stamp names
  io::RigConfig rig;                  // with its stereo pair
  depth::StereoDepthConfig stereo;
  std::vector<depth::FilterStage> filters;
  std::filesystem::path out;  // written as a whole once every frame is (StagedFolder)
};

struct StereoRecordingResult {
  std::size_t frames = 0;
  double valid_fraction = 0.0;  // of depth pixels, mean over frames
  double seconds = 0.0;
  double baseline_m = 0.0;
  PinholeCamera depth_camera;
  std::string timed_by;  // where the time stamps came from
};

// Throws InputError naming the file or key at fault (no stereo pair, unequal image counts).
StereoRecordingResult stereo_to_rgbd(const StereoRecordingConfig& config);

}  // namespace minemap::pipeline
