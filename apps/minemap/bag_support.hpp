#pragma once
// Recordings in rosbags for the subcommands: the --bag flags of `slam` and `run`, and the
// `dataset` command (from-bag, to-bag). Built from bag_support_ros1.cpp when ROS 1 is
// installed; without it (bag_support_none.cpp) the flags and the command are not offered.

#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "commands.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/rgbd_recording.hpp"

namespace minemap::app {

struct BagOptions {
  std::string bag;
  std::string rgb_topic, depth_topic, camera_info_topic;  // empty: TUM's names
};

// Whether this minemap reads rosbags (built with ROS 1).
[[nodiscard]] bool bags_supported();

// Adds --bag FILE and the topic flags (they need --bag); nothing without ROS 1. The --bag
// option excludes the option `dataset` (--dataset).
void add_bag_options(CLI::App& sub, BagOptions& options, CLI::Option* dataset);

struct OpenedRecording {
  std::unique_ptr<io::RgbdRecording> recording;
  io::RigConfig rig;
  std::string camera_source;  // the --camera value, or "BAG: TOPIC"
};

// The bag and its camera: --camera when given, else the bag's CameraInfo. Throws InputError
// naming the bag and topic.
[[nodiscard]] OpenedRecording open_bag(const BagOptions& options, const std::string& camera);

// `minemap dataset from-bag|to-bag`; nothing without ROS 1.
void add_dataset_command(CLI::App& root, Action& action);

}  // namespace minemap::app
