#pragma once
// An RGB-D recording as the pipeline reads it: associated colour and depth frames by index,
// whatever holds them (a TUM folder, a rosbag). Implementations load one frame at a time.

#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "minemap/geometry/rigid3.hpp"

namespace minemap::io {

struct RgbdFrame {
  double timestamp_s = 0.0;  // the RGB image's stamp
  double depth_timestamp_s = 0.0;
  cv::Mat rgb;      // CV_8UC3, OpenCV's BGR order
  cv::Mat depth_m;  // CV_32FC1 metres, 0 where invalid
};

class RgbdRecording {
 public:
  virtual ~RgbdRecording() = default;

  [[nodiscard]] virtual std::size_t size() const = 0;
  // The RGB stamp of frame index (seconds).
  [[nodiscard]] virtual double timestamp(std::size_t index) const = 0;
  // Loads and checks one frame; throws InputError naming frame_origin(index). Called from one
  // thread at a time (the run's loader thread).
  [[nodiscard]] virtual RgbdFrame load(std::size_t index) const = 0;
  // Where the frame's colour image is, for messages: a file, or "FILE.bag: TOPIC at STAMP".
  [[nodiscard]] virtual std::string frame_origin(std::size_t index) const = 0;
  // The folder or file the recording is.
  [[nodiscard]] virtual const std::filesystem::path& source() const = 0;
  // Its ground truth, when it has one.
  [[nodiscard]] virtual const std::optional<Trajectory>& groundtruth() const = 0;

 protected:
  RgbdRecording() = default;
  RgbdRecording(const RgbdRecording&) = default;
  RgbdRecording(RgbdRecording&&) = default;
  RgbdRecording& operator=(const RgbdRecording&) = default;
  RgbdRecording& operator=(RgbdRecording&&) = default;
};

}  // namespace minemap::io
