#pragma once
// The TUM RGB-D dataset layout: rgb.txt, depth.txt, optional groundtruth.txt,
// images under rgb/ and depth/ (16-bit PNG depth, 5000 units per metre).

#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "minemap/geometry/rigid3.hpp"
#include "minemap/io/rgbd_recording.hpp"

namespace minemap::io {

struct TumListEntry {
  double timestamp_s = 0.0;
  std::string relative_path;
};

// "timestamp filename" lines; throws InputError naming file:line when malformed
// or when timestamps do not increase.
[[nodiscard]] std::vector<TumListEntry> read_tum_list(const std::filesystem::path& file);

struct Association {
  std::size_t rgb_index = 0;
  std::size_t depth_index = 0;
};

// TUM's associate.py rule: candidate pairs closer than max_difference_s, taken
// greedily from the closest, each entry used once; sorted by RGB time.
[[nodiscard]] std::vector<Association> associate(const std::vector<TumListEntry>& rgb,
                                                 const std::vector<TumListEntry>& depth,
                                                 double max_difference_s);

struct TumDatasetConfig {
  double max_difference_s = 0.02;  // TUM associate.py default
  double depth_scale = 5000.0;     // PNG units per metre (TUM)
};

class TumDataset final : public RgbdRecording {
 public:
  // Reads the lists and associates them; throws InputError on a missing folder,
  // missing list, malformed list or when no pair associates (empty sequence).
  static TumDataset open(const std::filesystem::path& folder, TumDatasetConfig config = {});

  [[nodiscard]] std::size_t size() const override { return frames_.size(); }
  [[nodiscard]] const std::filesystem::path& folder() const { return folder_; }
  [[nodiscard]] const std::filesystem::path& source() const override { return folder_; }
  [[nodiscard]] double timestamp(std::size_t index) const override {
    return frames_.at(index).rgb_timestamp_s;
  }
  [[nodiscard]] std::filesystem::path rgb_path(std::size_t index) const;
  [[nodiscard]] std::filesystem::path depth_path(std::size_t index) const;
  // Loads and checks one frame: decodable PNGs, 16-bit depth, equal image sizes.
  [[nodiscard]] RgbdFrame load(std::size_t index) const override;
  [[nodiscard]] std::string frame_origin(std::size_t index) const override {
    return rgb_path(index).string();
  }
  // groundtruth.txt when present.
  [[nodiscard]] const std::optional<Trajectory>& groundtruth() const override {
    return groundtruth_;
  }

 private:
  struct Frame {
    double rgb_timestamp_s;
    double depth_timestamp_s;
    std::string rgb_relative;
    std::string depth_relative;
  };
  std::filesystem::path folder_;
  TumDatasetConfig config_;
  std::vector<Frame> frames_;
  std::optional<Trajectory> groundtruth_;
};

}  // namespace minemap::io
