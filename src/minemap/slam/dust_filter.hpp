#pragma once
// Airborne dust in front of the lens: a false near depth return and a bright speck on single
// pixels (DustFilterConfig in frame.hpp). Before extraction the specks are found in the
// depth image and painted out of both images, so FAST spends its corners on the rock.

#include <opencv2/core.hpp>

#include "minemap/slam/frame.hpp"

namespace minemap::slam {

// Pixels whose depth is valid and much nearer (depth < near_ratio x neighbour) than all but
// at most one of their valid 8-neighbours (two specks touch often enough to matter: FAST
// likes the pair), with at least five valid neighbours. CV_8UC1 mask, 255 on specks. The tip
// of a one-pixel-thin near object counts as one; anything thicker does not.
[[nodiscard]] cv::Mat find_dust_specks(const cv::Mat& depth_m, const DustFilterConfig& config);

// Replaces speck pixels by the median grey level of their non-speck neighbours and marks
// their depth invalid. Returns the number of specks; gray and depth_m are modified in place
// (pass copies). Does nothing when the filter is disabled or there is no depth image.
int remove_dust_specks(cv::Mat& gray, cv::Mat& depth_m, const DustFilterConfig& config);

}  // namespace minemap::slam
