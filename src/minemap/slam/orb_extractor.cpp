#include "minemap/slam/orb_extractor.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "minemap/core/error.hpp"

namespace minemap::slam {

namespace {

constexpr int kPatchRadius = 15;    // orientation patch (ORB's 31x31 patch)
constexpr int kPatternRadius = 13;  // BRIEF test points lie inside this disc
constexpr int kBorder = 16;         // keypoints keep this far from a level's edge
constexpr int kFastMargin = 3;      // FAST's own ring radius
constexpr std::size_t kDescriptorBits = 256;

// BRIEF's sampling (Calonder et al., G II): pairs from an isotropic Gaussian of
// sigma = patch size / 5, kept inside the disc so any rotation stays in the patch.
std::vector<std::array<int, 4>> make_pattern() {
  std::mt19937 random(20260501u);
  auto gaussian = [&random]() {
    // Box-Muller from the engine's raw output, identical on every platform.
    const double u1 = (static_cast<double>(random()) + 1.0) / 4294967297.0;
    const double u2 = static_cast<double>(random()) / 4294967296.0;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  };
  auto sample = [&]() {
    while (true) {
      const int x = static_cast<int>(std::lround(gaussian() * 31.0 / 5.0));
      const int y = static_cast<int>(std::lround(gaussian() * 31.0 / 5.0));
      if (x * x + y * y <= kPatternRadius * kPatternRadius) return std::array<int, 2>{x, y};
    }
  };
  std::vector<std::array<int, 4>> pattern;
  while (pattern.size() < kDescriptorBits) {
    const auto a = sample(), b = sample();
    if (a == b) continue;
    pattern.push_back({a[0], a[1], b[0], b[1]});
  }
  return pattern;
}

// Orientation by the intensity centroid of the disc around the keypoint (Rosin).
// Half-width of the orientation patch's row v: the largest |u| with u^2 + v^2 <= radius^2.
constexpr std::array<int, kPatchRadius + 1> kPatchHalfWidth = [] {
  std::array<int, kPatchRadius + 1> half{};
  for (int v = 0; v <= kPatchRadius; ++v) {
    while ((half[v] + 1) * (half[v] + 1) + v * v <= kPatchRadius * kPatchRadius) ++half[v];
  }
  return half;
}();

// The patch's moments in integers (exact: at most 31 x 15 x 255 per row), row by row over the
// disc's span, so that the inner loop is a plain vectorizable sum.
float intensity_centroid_angle(const cv::Mat& image, int x, int y) {
  std::int64_t m01 = 0, m10 = 0;
  for (int v = -kPatchRadius; v <= kPatchRadius; ++v) {
    const std::uint8_t* row = image.ptr<std::uint8_t>(y + v) + x;
    const int half = kPatchHalfWidth[static_cast<std::size_t>(std::abs(v))];
    int sum = 0, weighted = 0;
    for (int u = -half; u <= half; ++u) {
      sum += row[u];
      weighted += u * row[u];
    }
    m10 += weighted;
    m01 += static_cast<std::int64_t>(v) * sum;
  }
  return static_cast<float>(std::atan2(static_cast<double>(m01), static_cast<double>(m10)));
}

// The rotated pattern's pixels first, as offsets from the keypoint (a loop the compiler
// vectorizes), then the 256 comparisons.
Descriptor steered_brief(const cv::Mat& blurred, int x, int y, float angle,
                         const std::vector<double>& pattern_x,
                         const std::vector<double>& pattern_y) {
  const double c = std::cos(angle), s = std::sin(angle);
  const auto step = static_cast<int>(blurred.step1());
  std::array<int, 2 * kDescriptorBits> offset;
  for (std::size_t i = 0; i < offset.size(); ++i) {
    const int u = round_to_int(pattern_x[i] * c - pattern_y[i] * s);
    const int v = round_to_int(pattern_x[i] * s + pattern_y[i] * c);
    offset[i] = v * step + u;
  }
  const std::uint8_t* centre = blurred.ptr<std::uint8_t>(y) + x;
  Descriptor d{0, 0, 0, 0};
  for (std::size_t bit = 0; bit < kDescriptorBits; ++bit) {
    if (centre[offset[2 * bit]] < centre[offset[2 * bit + 1]]) {
      d[bit / 64] |= std::uint64_t{1} << (bit % 64);
    }
  }
  return d;
}

// Takes the strongest remaining corner of every cell in turn until `target` are chosen,
// so texture-rich cells cannot crowd out the rest of the image.
std::vector<cv::KeyPoint> round_robin(std::vector<std::vector<cv::KeyPoint>>& cells, int target) {
  for (auto& cell : cells) {
    std::stable_sort(cell.begin(), cell.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
      return a.response > b.response;
    });
  }
  std::vector<cv::KeyPoint> chosen;
  for (std::size_t rank = 0; static_cast<int>(chosen.size()) < target; ++rank) {
    bool any = false;
    for (const auto& cell : cells) {
      if (rank >= cell.size()) continue;
      any = true;
      chosen.push_back(cell[rank]);
      if (static_cast<int>(chosen.size()) == target) break;
    }
    if (!any) break;
  }
  return chosen;
}

}  // namespace

struct OrbExtractor::LevelFeatures {
  std::vector<OrbKeypoint> keypoints;
  std::vector<Descriptor> descriptors;
};

OrbExtractor::OrbExtractor(OrbConfig config) : config_(config) {
  for (const std::array<int, 4>& pair : make_pattern()) {
    pattern_x_.insert(pattern_x_.end(),
                      {static_cast<double>(pair[0]), static_cast<double>(pair[2])});
    pattern_y_.insert(pattern_y_.end(),
                      {static_cast<double>(pair[1]), static_cast<double>(pair[3])});
  }
  if (config_.features <= 0 || config_.levels <= 0 || config_.scale_factor < 1.0 ||
      config_.cell_size_px < 8) {
    throw InputError("ORB config: features, levels, scale factor >= 1 and cell size >= 8 needed");
  }
  const double inverse = 1.0 / config_.scale_factor;
  const double first =
      config_.features * (1.0 - inverse) / (1.0 - std::pow(inverse, config_.levels) + 1e-300);
  int assigned = 0;
  for (int level = 0; level < config_.levels; ++level) {
    scales_.push_back(std::pow(config_.scale_factor, level));
    const int n = level + 1 == config_.levels
                      ? std::max(0, config_.features - assigned)
                      : static_cast<int>(std::lround(first * std::pow(inverse, level)));
    features_per_level_.push_back(config_.scale_factor == 1.0 ? config_.features / config_.levels
                                                              : n);
    assigned += features_per_level_.back();
  }
}

OrbExtractor::LevelFeatures OrbExtractor::extract_level(const cv::Mat& image, int level) const {
  LevelFeatures out;
  const int x_end = image.cols - kBorder, y_end = image.rows - kBorder;
  if (x_end - kBorder < config_.cell_size_px || y_end - kBorder < config_.cell_size_px) return out;
  const int columns = (x_end - kBorder) / config_.cell_size_px;
  const int rows = (y_end - kBorder) / config_.cell_size_px;
  const double cell_w = static_cast<double>(x_end - kBorder) / columns;
  const double cell_h = static_cast<double>(y_end - kBorder) / rows;
  std::vector<std::vector<cv::KeyPoint>> cells(static_cast<std::size_t>(columns * rows));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) {
      const int x0 = kBorder + static_cast<int>(c * cell_w),
                x1 = kBorder + static_cast<int>((c + 1) * cell_w);
      const int y0 = kBorder + static_cast<int>(r * cell_h),
                y1 = kBorder + static_cast<int>((r + 1) * cell_h);
      const cv::Mat cell = image(cv::Range(y0 - kFastMargin, y1 + kFastMargin),
                                 cv::Range(x0 - kFastMargin, x1 + kFastMargin));
      std::vector<cv::KeyPoint>& found = cells[static_cast<std::size_t>(r * columns + c)];
      cv::FAST(cell, found, config_.fast_threshold, true);
      if (found.empty()) cv::FAST(cell, found, config_.fast_min_threshold, true);
      for (cv::KeyPoint& k : found) {
        k.pt.x += static_cast<float>(x0 - kFastMargin);
        k.pt.y += static_cast<float>(y0 - kFastMargin);
      }
      std::erase_if(found, [&](const cv::KeyPoint& k) {
        return k.pt.x < x0 || k.pt.x >= x1 || k.pt.y < y0 || k.pt.y >= y1;
      });
    }
  }
  const std::vector<cv::KeyPoint> chosen =
      round_robin(cells, features_per_level_[static_cast<std::size_t>(level)]);
  cv::Mat blurred;
  cv::GaussianBlur(image, blurred, cv::Size(7, 7), 2.0, 2.0, cv::BORDER_REFLECT_101);
  const auto scale = static_cast<float>(scales_[static_cast<std::size_t>(level)]);
  for (const cv::KeyPoint& k : chosen) {
    const int x = static_cast<int>(k.pt.x), y = static_cast<int>(k.pt.y);
    const float angle = intensity_centroid_angle(image, x, y);
    // Pixel centres of a resized level sit at (x + 0.5) * scale - 0.5 in level 0.
    const Eigen::Vector2f pixel((static_cast<float>(x) + 0.5f) * scale - 0.5f,
                                (static_cast<float>(y) + 0.5f) * scale - 0.5f);
    out.keypoints.push_back({pixel, level, angle, k.response});
    out.descriptors.push_back(steered_brief(blurred, x, y, angle, pattern_x_, pattern_y_));
  }
  return out;
}

OrbFeatures OrbExtractor::extract(const cv::Mat& gray) const {
  if (gray.empty() || gray.type() != CV_8UC1) {
    throw InputError("ORB extraction needs a non-empty 8-bit gray image");
  }
  std::vector<cv::Mat> pyramid(static_cast<std::size_t>(config_.levels));
  pyramid[0] = gray;
  for (std::size_t level = 1; level < pyramid.size(); ++level) {
    const cv::Size size(static_cast<int>(std::lround(gray.cols / scales_[level])),
                        static_cast<int>(std::lround(gray.rows / scales_[level])));
    cv::resize(pyramid[level - 1], pyramid[level], size, 0.0, 0.0, cv::INTER_LINEAR);
  }
  std::vector<LevelFeatures> levels(pyramid.size());
  tbb::parallel_for(std::size_t{0}, pyramid.size(), [&](std::size_t level) {
    levels[level] = extract_level(pyramid[level], static_cast<int>(level));
  });
  OrbFeatures features;
  for (LevelFeatures& level : levels) {
    features.keypoints.insert(features.keypoints.end(), level.keypoints.begin(),
                              level.keypoints.end());
    features.descriptors.insert(features.descriptors.end(), level.descriptors.begin(),
                                level.descriptors.end());
  }
  return features;
}

}  // namespace minemap::slam
