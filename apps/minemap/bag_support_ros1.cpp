// rosbags for the subcommands, through the ROS 1 adapter (src/minemap/ros1).

#include <spdlog/spdlog.h>

#include <chrono>

#include "bag_support.hpp"
#include "cli_support.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/ros1/bag_recording.hpp"
#include "minemap/ros1/bag_writer.hpp"

namespace minemap::app {

namespace fs = std::filesystem;

namespace {

ros1::BagRecordingConfig bag_config(const BagOptions& o) {
  ros1::BagRecordingConfig c;
  if (!o.rgb_topic.empty()) c.topics.rgb = o.rgb_topic;
  if (!o.depth_topic.empty()) c.topics.depth = o.depth_topic;
  if (!o.camera_info_topic.empty()) c.topics.camera_info = o.camera_info_topic;
  return c;
}

void add_topic_flags(CLI::App& sub, BagOptions& o, CLI::Option* bag) {
  const ros1::BagTopics tum;
  CLI::Option* rgb = sub.add_option("--rgb-topic", o.rgb_topic,
                                    "Colour images (sensor_msgs/Image: rgb8, bgr8, mono8); "
                                    "default " +
                                        tum.rgb);
  CLI::Option* depth = sub.add_option("--depth-topic", o.depth_topic,
                                      "Depth images (16UC1 mm, 32FC1 m); default " + tum.depth);
  CLI::Option* info = sub.add_option("--camera-info-topic", o.camera_info_topic,
                                     "sensor_msgs/CameraInfo of the colour camera, used "
                                     "without --camera; default " +
                                         tum.camera_info);
  if (bag) {
    rgb->needs(bag);
    depth->needs(bag);
    info->needs(bag);
  }
}

struct FromBagOptions {
  BagOptions bag;
  std::string camera, out;
  std::size_t max_frames = 0;
};

void from_bag(const FromBagOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const OpenedRecording opened = open_bag(o.bag, o.camera);
  const auto& bag = static_cast<const ros1::BagRecording&>(*opened.recording);
  const std::size_t frames = ros1::write_tum_folder(bag, opened.rig, o.out, o.max_frames);
  spdlog::info("dataset: {} frames of {} -> {} (camera from {}) in {:.1f} s", frames, o.bag.bag,
               o.out, opened.camera_source,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
}

struct ToBagOptions {
  std::string dataset, camera, out, depth_encoding = "32FC1";
  BagOptions topics;
  std::size_t max_frames = 0;
};

void to_bag(const ToBagOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const io::RigConfig rig = recording_rig(o.camera, o.dataset);
  const io::TumDataset dataset = io::TumDataset::open(o.dataset, {0.02, rig.depth_scale});
  ros1::BagWriteConfig c;
  c.topics = bag_config(o.topics).topics;
  c.depth_millimetres = o.depth_encoding == "16UC1";
  c.max_frames = o.max_frames;
  const std::size_t frames = ros1::write_rgbd_bag(dataset, rig.color_camera(), o.out, c);
  spdlog::info("dataset: {} frames of {} -> {} ({}, {}, {}) in {:.1f} s", frames, o.dataset, o.out,
               c.topics.rgb, c.topics.depth, c.topics.camera_info,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
}

}  // namespace

bool bags_supported() { return true; }

void add_bag_options(CLI::App& sub, BagOptions& o, CLI::Option* dataset) {
  CLI::Option* bag = sub.add_option("--bag", o.bag,
                                    "A rosbag (ROS 1) instead of --dataset: colour and depth "
                                    "images associated by stamp, the camera from --camera or "
                                    "its CameraInfo (docs/ros.md)");
  if (dataset) bag->excludes(dataset);
  add_topic_flags(sub, o, bag);
}

OpenedRecording open_bag(const BagOptions& options, const std::string& camera) {
  auto recording = ros1::BagRecording::open(options.bag, bag_config(options));
  OpenedRecording opened;
  if (camera.empty()) {
    opened.rig = recording->camera();
    opened.camera_source = options.bag + ": " + recording->topics().camera_info;
    spdlog::info("camera: {} (the bag's CameraInfo)", opened.camera_source);
  } else {
    opened.rig = recording_rig(camera, {});
    opened.camera_source = camera;
  }
  spdlog::info("bag: {}: {} frames ({} with {}, depth {})", options.bag, recording->size(),
               recording->topics().rgb, recording->topics().depth, recording->depth_encoding());
  opened.recording = std::move(recording);
  return opened;
}

void add_dataset_command(CLI::App& root, Action& action) {
  CLI::App* dataset =
      root.add_subcommand("dataset", "RGB-D recordings between rosbags and folders");
  dataset->require_subcommand(1);

  auto from = std::make_shared<FromBagOptions>();
  CLI::App* f = dataset->add_subcommand(
      "from-bag",
      "A rosbag's colour and depth images (associated by stamp) to a TUM folder with "
      "camera.yaml from its CameraInfo (or --camera)");
  f->add_option("bag", from->bag.bag, "The rosbag (ROS 1)")->required();
  f->add_option("--out", from->out, "Output folder (written as a whole)")->required();
  f->add_option("--camera", from->camera,
                "Camera/rig file or named camera for camera.yaml instead of the CameraInfo");
  f->add_option("--max-frames", from->max_frames, "Only the first N frames (0: all)")
      ->capture_default_str();
  add_topic_flags(*f, from->bag, nullptr);
  f->callback([from, &action] { action = [from] { from_bag(*from); }; });

  auto to = std::make_shared<ToBagOptions>();
  CLI::App* t = dataset->add_subcommand(
      "to-bag",
      "A TUM folder to a rosbag with TUM's topics, types and encodings (rgb8 colour, "
      "32FC1 depth in metres or 16UC1 in millimetres, CameraInfo)");
  t->add_option("--dataset", to->dataset, "TUM-layout RGB-D folder")->required();
  t->add_option("--camera", to->camera, camera_option_help());
  t->add_option("--out", to->out, "The bag to write (atomically)")->required();
  t->add_option("--max-frames", to->max_frames, "Only the first N frames (0: all)")
      ->capture_default_str();
  t->add_option("--depth-encoding", to->depth_encoding, "32FC1 (metres, TUM) | 16UC1 (mm)")
      ->capture_default_str()
      ->check(CLI::IsMember({"32FC1", "16UC1"}));
  add_topic_flags(*t, to->topics, nullptr);
  t->callback([to, &action] {
    require_camera(to->camera, to->dataset);
    action = [to] { to_bag(*to); };
  });
}

}  // namespace minemap::app
