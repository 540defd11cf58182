#pragma once
// Recordings to and from rosbags: any RGB-D recording written as a bag with TUM's topics, types
// and encodings (rgb8 colour, 32FC1 metres or 16UC1 millimetres depth, CameraInfo), and a bag
// recording written out as a TUM folder with its camera.yaml.

#include <filesystem>

#include "minemap/geometry/camera.hpp"
#include "minemap/io/rgbd_recording.hpp"
#include "minemap/ros1/bag_recording.hpp"

namespace minemap::ros1 {

struct BagWriteConfig {
  BagTopics topics;
  bool depth_millimetres = false;  // 16UC1 as RealSense/OAK; default 32FC1 metres as TUM
  std::size_t max_frames = 0;      // 0: all
  // TUM's optical frames.
  std::string rgb_frame_id = "/openni_rgb_optical_frame";
  std::string depth_frame_id = "/openni_depth_optical_frame";
};

// Each frame as a colour and a depth image stamped with its own times (bag time = header
// stamp), and the camera's CameraInfo with every colour image; written atomically. Returns the
// frames written.
std::size_t write_rgbd_bag(const io::RgbdRecording& recording, const PinholeCamera& camera,
                           const std::filesystem::path& bag, const BagWriteConfig& config = {});

// The bag's associated frames as a TUM folder (rgb/, depth/ as 16-bit PNG at rig.depth_scale,
// rgb.txt, depth.txt, camera.yaml from rig), named by their stamps; the folder is moved into
// place only once complete (io::StagedFolder). Returns the frames written.
std::size_t write_tum_folder(const BagRecording& recording, const io::RigConfig& rig,
                             const std::filesystem::path& out, std::size_t max_frames = 0);

}  // namespace minemap::ros1
