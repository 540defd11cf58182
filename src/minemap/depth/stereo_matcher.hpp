#pragma once
// Disparity from a rectified stereo pair: semi-global matching (OpenCV SGBM), a left-right
// consistency check that invalidates occluded and mismatched pixels, optional extended range
// for close objects, a uniqueness (confidence) threshold and subpixel refinement to 1/32 px
// (seed, sec. 3.3.3); depth = f * B / d.

#include <memory>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "minemap/depth/sgm.hpp"

namespace minemap::depth {

struct StereoMatcherConfig {
  int min_disparity = 0;
  int num_disparities = 96;         // search range [px], multiple of 16 (OAK-D: 96)
  bool extended_disparity = false;  // doubles the range: objects closer by half (OAK-D's mode)
  int block_size = 5;               // odd
  int p1 = 8;                       // SGM smoothness penalties per channel and block pixel
  int p2 = 32;                      // (OpenCV's stereo_match sample: 8 and 32)
  int uniqueness_ratio = 15;        // [%] the best cost must beat the second best by this
  bool left_right_check = true;
  // The right view is matched on the mirrored pair at 1/left_right_downscale resolution: 2
  // costs 1/8 of the left pass (the tolerance grows to 2 px); 1 is the full-resolution check.
  int left_right_downscale = 2;
  float left_right_max_diff_px = 1.0f;  // at full resolution
  int subpixel_levels = 32;             // seed: 32; 16 keeps SGBM's own fixed-point result
  int pre_filter_cap = 63;
  bool full_dp = false;  // 8 paths (slow) instead of SGBM's 3-way mode (the fastest, measured)
  // The left view matched by our own SGM (sgm.hpp: OpenCV's cost, left, right and up paths,
  // 1/32 px from the parabola on its aggregated costs) instead of OpenCV's 3-way SGBM plus the
  // block-SAD refinement: less CPU, Aloe figures in docs/depth.md. Needs min_disparity 0.
  bool own_sgm = true;
};

// Invalid pixels are 0 in every disparity map (a disparity must be positive to give depth).
class StereoMatcher {
 public:
  explicit StereoMatcher(StereoMatcherConfig config);
  // SGBM keeps work buffers: one matcher per sequence, moved, never shared between copies.
  StereoMatcher(const StereoMatcher&) = delete;
  StereoMatcher& operator=(const StereoMatcher&) = delete;
  StereoMatcher(StereoMatcher&&) = default;
  StereoMatcher& operator=(StereoMatcher&&) = default;

  // Rectified CV_8UC1 (or CV_8UC3) images of equal size; CV_32FC1 disparity of the left view [px].
  [[nodiscard]] cv::Mat disparity(const cv::Mat& left, const cv::Mat& right);
  [[nodiscard]] const StereoMatcherConfig& config() const { return config_; }

 private:
  [[nodiscard]] cv::Mat right_disparity(const cv::Mat& left_gray, const cv::Mat& right_gray);
  [[nodiscard]] cv::Mat left_disparity(const cv::Mat& left_gray, const cv::Mat& right_gray);
  [[nodiscard]] int range() const;

  StereoMatcherConfig config_;
  cv::Ptr<cv::StereoSGBM> sgbm_;            // the left view (OpenCV)
  std::unique_ptr<SemiGlobalMatcher> own_;  // the left view (ours), when own_sgm
  cv::Ptr<cv::StereoSGBM> sgbm_right_;      // the mirrored right view, run alongside
};

// Invalidates left disparities whose match in the right view does not point back within
// max_diff_px (occlusions, mismatches). Both CV_32FC1 in full-resolution pixels, 0 = invalid;
// the right map may be at 1/k of the left's size (k = 2: each right pixel covers 2x2 left
// pixels). Right pixels beyond right_valid_until_x (full-resolution column) had no search
// range (the right image's border band): not checked.
void left_right_check(cv::Mat& left_disparity, const cv::Mat& right_disparity, float max_diff_px,
                      int right_valid_until_x);

// Parabola through the block-matching costs at d-1, d, d+1 (sum of absolute differences on
// the images), quantised to 1/levels px.
void refine_subpixel(cv::Mat& disparity, const cv::Mat& left_gray, const cv::Mat& right_gray,
                     int block_size, int levels);

// Depth [m] = fx * baseline / disparity; 0 where the disparity is 0. CV_32FC1.
[[nodiscard]] cv::Mat disparity_to_depth(const cv::Mat& disparity_px, double fx, double baseline_m);

}  // namespace minemap::depth
