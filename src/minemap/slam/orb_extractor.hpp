#pragma once
// ORB features (oriented FAST + steered BRIEF) on a scale pyramid, spread evenly over
// the image by per-cell FAST with an adaptive threshold and round-robin cell selection.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "minemap/core/fast_math.hpp"

namespace minemap::slam {

// A 256-bit binary descriptor.
using Descriptor = std::array<std::uint64_t, 4>;

[[nodiscard]] inline int hamming_distance(const Descriptor& a, const Descriptor& b) {
  return popcount64(a[0] ^ b[0]) + popcount64(a[1] ^ b[1]) + popcount64(a[2] ^ b[2]) +
         popcount64(a[3] ^ b[3]);
}

struct OrbConfig {
  int features = 1000;        // ORB-SLAM's TUM RGB-D setting
  double scale_factor = 1.2;  // between pyramid levels
  int levels = 8;
  int fast_threshold = 20;     // first try in each cell
  int fast_min_threshold = 7;  // retry in cells where the first found nothing
  int cell_size_px = 35;       // detection cell edge (ORB-SLAM uses 30 + margins)
};

// A keypoint in raw (distorted) level-0 pixel coordinates.
struct OrbKeypoint {
  Eigen::Vector2f pixel;
  int octave = 0;
  float angle_rad = 0.0f;
  float response = 0.0f;
};

struct OrbFeatures {
  std::vector<OrbKeypoint> keypoints;
  std::vector<Descriptor> descriptors;
};

class OrbExtractor {
 public:
  explicit OrbExtractor(OrbConfig config);

  // gray: CV_8UC1. Levels are processed in parallel; the result is deterministic.
  [[nodiscard]] OrbFeatures extract(const cv::Mat& gray) const;

  [[nodiscard]] const OrbConfig& config() const { return config_; }
  // scale_factor^level, the size of a level-`level` pixel in level-0 pixels.
  [[nodiscard]] const std::vector<double>& level_scales() const { return scales_; }

 private:
  struct LevelFeatures;
  [[nodiscard]] LevelFeatures extract_level(const cv::Mat& level_image, int level) const;

  OrbConfig config_;
  std::vector<double> scales_;
  std::vector<int> features_per_level_;
  // 256 point pairs inside a disc of radius 13, drawn once: points 2b and 2b + 1 (x and y
  // apart) make bit b.
  std::vector<double> pattern_x_, pattern_y_;
};

}  // namespace minemap::slam
