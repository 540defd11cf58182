#pragma once
// A rosbag as an RGB-D recording: colour and depth images (sensor_msgs/Image) on two topics,
// associated by their header stamps as a TUM folder's lists are (io::associate), and the
// camera from a sensor_msgs/CameraInfo topic. Frames are read from the bag one at a time.

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "minemap/io/camera_config.hpp"
#include "minemap/io/rgbd_recording.hpp"

namespace minemap::ros1 {

// TUM's topic names (its .bag files) as the defaults.
struct BagTopics {
  std::string rgb = "/camera/rgb/image_color";
  std::string depth = "/camera/depth/image";
  std::string camera_info = "/camera/rgb/camera_info";
};

struct BagRecordingConfig {
  BagTopics topics;
  double max_difference_s = 0.02;  // as io::TumDatasetConfig (TUM associate.py)
};

class BagRecording final : public io::RgbdRecording {
 public:
  // Opens and indexes the bag: every message of both image topics is read once for its stamp
  // and encoding. Throws InputError naming the bag (and the topic) for an unreadable, truncated
  // or unindexed bag, a missing topic, a topic of another type, an unknown encoding, or when no
  // colour and depth images associate.
  static std::unique_ptr<BagRecording> open(const std::filesystem::path& bag,
                                            BagRecordingConfig config = {});
  ~BagRecording() override;
  BagRecording(const BagRecording&) = delete;
  BagRecording& operator=(const BagRecording&) = delete;

  [[nodiscard]] std::size_t size() const override;
  [[nodiscard]] double timestamp(std::size_t index) const override;
  [[nodiscard]] io::RgbdFrame load(std::size_t index) const override;
  [[nodiscard]] std::string frame_origin(std::size_t index) const override;
  [[nodiscard]] const std::filesystem::path& source() const override { return bag_; }
  [[nodiscard]] const std::optional<Trajectory>& groundtruth() const override {
    return groundtruth_;
  }

  // The first CameraInfo's camera as a rig: depth registered to colour, depth_scale the PNG
  // scale minemap dataset from-bag writes (5000 per metre for 32FC1 depth, 1000 for 16UC1).
  // Throws InputError naming the bag and topic when the topic is absent or uncalibrated.
  [[nodiscard]] io::RigConfig camera() const;
  [[nodiscard]] const BagTopics& topics() const { return config_.topics; }
  // The depth topic's encoding ("16UC1" or "32FC1").
  [[nodiscard]] const std::string& depth_encoding() const;

  struct Index;  // the bag and its message handles (bag_recording.cpp)

 private:
  BagRecording(std::filesystem::path bag, BagRecordingConfig config);

  std::filesystem::path bag_;
  BagRecordingConfig config_;
  std::unique_ptr<Index> index_;
  std::optional<Trajectory> groundtruth_;  // none: bags carry no ground truth here
};

}  // namespace minemap::ros1
