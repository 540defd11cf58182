#pragma once
// Our semi-global matcher (Hirschmueller 2008): the matching cost OpenCV's SGBM uses
// (Birchfield-Tomasi on the Sobel-x image capped at +-pre_filter_cap, plus a quarter of it on
// the intensities, summed over a block), aggregated along three paths (left, right, up) or five
// (and the two upper diagonals) in one top-down sweep, winner-takes-all with a uniqueness ratio
// and a parabola to 1/16 or 1/32 px. The right view's disparities fall out of the same cost volume,
// so the left-right check needs no second match. 16-lane vectors (AVX2 where the CPU has it).

#include <opencv2/core.hpp>
#include <vector>

namespace minemap::depth {

struct SgmConfig {
  int num_disparities = 96;  // multiple of 16; disparities 0 .. num_disparities - 1
  int block_size = 5;        // odd
  int p1 = 8 * 25;           // smoothness penalties on the block-summed cost
  int p2 = 32 * 25;
  int uniqueness_ratio = 10;  // [%]
  int pre_filter_cap = 63;
  // Left, right and up (false: OpenCV's 3-way set, better on Aloe and 40 % cheaper) or also
  // the two upper diagonals (true: OpenCV's 5-path SGBM).
  bool diagonal_paths = false;
  int subpixel_levels = 16;  // 16 or 32: the parabola through the summed costs, to 1/levels px
  bool left_right_check = true;
  int left_right_max_diff = 1;  // [px] between the left disparity and the right view's
  int stripe_rows = 200;        // rows per independently swept stripe (fixed: deterministic)
  int stripe_overlap = 24;      // rows a stripe starts early so that its vertical paths settle
};

class SemiGlobalMatcher {
 public:
  explicit SemiGlobalMatcher(SgmConfig config);
  // Rectified CV_8UC1 images of equal size; CV_32FC1 disparity [px], 0 = invalid (the
  // num_disparities-wide band at the left edge has no full search range: invalid).
  [[nodiscard]] cv::Mat compute(const cv::Mat& left, const cv::Mat& right);
  [[nodiscard]] const SgmConfig& config() const { return config_; }

  // Work buffers of one stripe (kept between frames).
  struct Workspace {
    std::vector<short> pixel_cost, hsum, cost, sum;
    std::vector<short> path_lr, path_rl;
    std::vector<short> path_up[2], path_upleft[2], path_upright[2];
    std::vector<short> min_up[2], min_upleft[2], min_upright[2];
    std::vector<short> right_sum;  // the row's summed costs indexed by right pixel
    std::vector<short> right_disparity, disparity16;
  };

 private:
  SgmConfig config_;
  std::vector<unsigned char> left_filtered_, right_filtered_;
  std::vector<Workspace> workspaces_;
};

// Whether the config's path costs fit 16 bits (else the constructor throws).
[[nodiscard]] bool sgm_supports(const SgmConfig& config);

}  // namespace minemap::depth
