#include "minemap/depth/filters.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <random>

#include "minemap/core/error.hpp"
#include "minemap/depth/depth_metrics.hpp"

namespace minemap::depth {
namespace {

// An analytic scene in a 320x240 depth camera: a floor-to-wall gradient (1.5 m to 4 m) with a
// box 1 m nearer in the middle, depth in metres.
cv::Mat scene_truth() {
  cv::Mat truth(240, 320, CV_32FC1);
  for (int y = 0; y < truth.rows; ++y) {
    for (int x = 0; x < truth.cols; ++x) {
      float z = 4.0f - 2.5f * static_cast<float>(y) / static_cast<float>(truth.rows);
      if (x >= 120 && x < 200 && y >= 80 && y < 160) z -= 1.0f;
      truth.at<float>(y, x) = z;
    }
  }
  return truth;
}

// Sensor conditions as the seed names them: noise grows with z^2 as in stereo; dust adds
// outlier speckles and salt noise; darkness loses texture, so more and larger holes.
struct Condition {
  const char* name;
  float noise_per_m2;  // depth noise sigma [m] at 1 m
  double hole_rate;    // single missing pixels
  int hole_blobs;      // missing 3-7 px blobs
  double salt_rate;    // isolated wild values
  int speckles;        // small wrong patches
};

cv::Mat observe(const cv::Mat& truth, const Condition& c, std::mt19937& random) {
  cv::Mat depth = truth.clone();
  std::normal_distribution<float> noise(0.0f, 1.0f);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      float& z = depth.at<float>(y, x);
      z += c.noise_per_m2 * z * z * noise(random);
      if (unit(random) < c.hole_rate) z = 0.0f;
      if (unit(random) < c.salt_rate) z = static_cast<float>(0.3 + 8.0 * unit(random));
    }
  }
  std::uniform_int_distribution<int> px(0, depth.cols - 1), py(0, depth.rows - 1), size(1, 3);
  for (int i = 0; i < c.hole_blobs; ++i)
    cv::circle(depth, {px(random), py(random)}, size(random), cv::Scalar(0), -1);
  for (int i = 0; i < c.speckles; ++i) {
    cv::circle(depth, {px(random), py(random)}, size(random), cv::Scalar(0.3 + 0.5 * unit(random)),
               -1);
  }
  return depth;
}

const std::vector<Condition> kConditions = {{"clear", 0.004f, 0.02, 20, 0.001, 5},
                                            {"dusty", 0.006f, 0.05, 60, 0.01, 60},
                                            {"dark", 0.012f, 0.12, 200, 0.003, 20}};

TEST(DepthFilters, MedianRemovesSaltAndKeepsHoles) {
  cv::Mat depth(20, 20, CV_32FC1, cv::Scalar(2.0f));
  depth.at<float>(5, 5) = 9.0f;
  depth.at<float>(10, 10) = 0.0f;
  const cv::Mat out = median_filter(depth, {3});
  EXPECT_FLOAT_EQ(out.at<float>(5, 5), 2.0f);
  EXPECT_FLOAT_EQ(out.at<float>(10, 10), 0.0f);
  EXPECT_THROW((void)median_filter(depth, {4}), InputError);
}

TEST(DepthFilters, RangeAndSpeckle) {
  cv::Mat depth(40, 40, CV_32FC1, cv::Scalar(2.0f));
  depth(cv::Rect(5, 5, 3, 3)).setTo(0.5f);  // a 9 px speckle
  depth.at<float>(30, 30) = 20.0f;
  const cv::Mat ranged = range_filter(depth, {0.2f, 10.0f});
  EXPECT_FLOAT_EQ(ranged.at<float>(30, 30), 0.0f);
  const cv::Mat clean = remove_speckles(ranged, {20, 0.03f});
  EXPECT_FLOAT_EQ(clean.at<float>(6, 6), 0.0f);
  EXPECT_FLOAT_EQ(clean.at<float>(20, 20), 2.0f);
  EXPECT_THROW((void)range_filter(depth, {5.0f, 1.0f}), InputError);
}

// The definition: a flood fill over 4-neighbours whose depths differ by at most the relative
// step; regions under the size limit are cleared (a NaN reading is a region of its own).
cv::Mat speckles_by_flood_fill(const cv::Mat& depth, const SpeckleConfig& config) {
  cv::Mat out = depth.clone();
  cv::Mat seen(depth.size(), CV_8UC1, cv::Scalar(0));
  const auto close = [&](float a, float b) {
    return std::abs(a - b) <= config.max_relative_step * std::min(a, b);
  };
  for (int y0 = 0; y0 < depth.rows; ++y0) {
    for (int x0 = 0; x0 < depth.cols; ++x0) {
      if (depth.at<float>(y0, x0) <= 0.0f || seen.at<uchar>(y0, x0)) continue;
      std::vector<cv::Point> region, stack{{x0, y0}};
      seen.at<uchar>(y0, x0) = 1;
      while (!stack.empty()) {
        const cv::Point p = stack.back();
        stack.pop_back();
        region.push_back(p);
        for (const cv::Point d :
             {cv::Point(1, 0), cv::Point(-1, 0), cv::Point(0, 1), cv::Point(0, -1)}) {
          const cv::Point q = p + d;
          if (q.x < 0 || q.y < 0 || q.x >= depth.cols || q.y >= depth.rows || seen.at<uchar>(q))
            continue;
          if (depth.at<float>(q) <= 0.0f || !close(depth.at<float>(p), depth.at<float>(q)))
            continue;
          seen.at<uchar>(q) = 1;
          stack.push_back(q);
        }
      }
      if (static_cast<int>(region.size()) < config.max_size_px) {
        for (const cv::Point& p : region) out.at<float>(p) = 0.0f;
      }
    }
  }
  return out;
}

TEST(DepthFilters, SpeckleRemovalEqualsAFloodFillOnNoisyMaps) {
  std::mt19937 random(5);
  for (int trial = 0; trial < 12; ++trial) {
    cv::Mat depth(61 + trial, 83 - trial, CV_32FC1);
    std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
    for (int y = 0; y < depth.rows; ++y) {
      for (int x = 0; x < depth.cols; ++x) {
        float z = 1.0f + 0.02f * static_cast<float>(x) + (x / 9 + y / 7) % 3 * 0.4f;  // patches
        if (uniform(random) < 0.15f) z *= 1.0f + uniform(random);                     // outliers
        if (uniform(random) < 0.1f) z = 0.0f;                                         // holes
        if (uniform(random) < 0.005f) z = std::numeric_limits<float>::quiet_NaN();
        depth.at<float>(y, x) = z;
      }
    }
    const SpeckleConfig config{5 + 10 * (trial % 4), 0.02f + 0.01f * static_cast<float>(trial % 3)};
    const cv::Mat expected = speckles_by_flood_fill(depth, config);
    const cv::Mat got = remove_speckles(depth, config);
    int differing = 0, cleared = 0;
    for (int y = 0; y < depth.rows; ++y) {
      for (int x = 0; x < depth.cols; ++x) {
        const float a = expected.at<float>(y, x), b = got.at<float>(y, x);
        differing += !(a == b || (std::isnan(a) && std::isnan(b)));
        cleared += depth.at<float>(y, x) > 0.0f && a == 0.0f;
      }
    }
    EXPECT_EQ(differing, 0) << "trial " << trial;
    EXPECT_GT(cleared, 0) << "trial " << trial;  // the maps have speckles to remove
  }
}

TEST(DepthFilters, SpatialFillsHolesButNotAcrossEdges) {
  cv::Mat depth(30, 60, CV_32FC1, cv::Scalar(2.0f));
  depth(cv::Rect(30, 0, 30, 30)).setTo(3.0f);  // a depth step at x = 30
  depth(cv::Rect(10, 10, 4, 4)).setTo(0.0f);   // hole inside the flat part
  depth(cv::Rect(28, 0, 4, 30)).setTo(0.0f);   // hole across the step, full height
  SpatialConfig config;
  config.fill_occlusions = false;
  const cv::Mat out = spatial_filter(depth, config);
  EXPECT_NEAR(out.at<float>(12, 12), 2.0f, 1e-4);
  EXPECT_FLOAT_EQ(out.at<float>(12, 29), 0.0f);  // not bridged between 2 m and 3 m
  config.fill_occlusions = true;                 // an occlusion shadow belongs to the far surface
  EXPECT_FLOAT_EQ(spatial_filter(depth, config).at<float>(12, 29), 3.0f);
  EXPECT_FLOAT_EQ(out.at<float>(5, 27), 2.0f);  // the edge stays sharp
  EXPECT_FLOAT_EQ(out.at<float>(5, 32), 3.0f);
}

TEST(DepthFilters, TemporalAveragesNoiseAndPersistsMissingPixels) {
  TemporalFilter filter({0.4f, 0.05f, 2});
  std::mt19937 random(3);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  double raw_sq = 0.0, filtered_sq = 0.0;
  cv::Mat out;
  for (int frame = 0; frame < 30; ++frame) {
    cv::Mat depth(10, 10, CV_32FC1);
    depth.forEach<float>([&](float& z, const int*) { z = 2.0f + noise(random); });
    out = filter.apply(depth);
    if (frame >= 10) {
      raw_sq += cv::norm(depth - 2.0f, cv::NORM_L2SQR);
      filtered_sq += cv::norm(out - 2.0f, cv::NORM_L2SQR);
    }
  }
  EXPECT_LT(filtered_sq, 0.5 * raw_sq);
  const cv::Mat missing(10, 10, CV_32FC1, cv::Scalar(0.0f));
  EXPECT_GT(filter.apply(missing).at<float>(3, 3), 1.9f);  // persisted, frame 1
  EXPECT_GT(filter.apply(missing).at<float>(3, 3), 1.9f);  // frame 2
  EXPECT_FLOAT_EQ(filter.apply(missing).at<float>(3, 3), 0.0f);
}

// The median of the valid pixels of each (image-clipped) window, by brute force.
float reference_median(const cv::Mat& d, int y, int x, int half) {
  if (d.at<float>(y, x) <= 0.0f) return 0.0f;
  std::vector<float> valid;
  for (int yy = std::max(0, y - half); yy <= std::min(d.rows - 1, y + half); ++yy) {
    for (int xx = std::max(0, x - half); xx <= std::min(d.cols - 1, x + half); ++xx) {
      if (d.at<float>(yy, xx) > 0.0f) valid.push_back(d.at<float>(yy, xx));
    }
  }
  std::sort(valid.begin(), valid.end());
  return valid[valid.size() / 2];
}

TEST(DepthFilters, MedianNextToHolesIsTheMedianOfTheValidPixels) {
  std::mt19937 random(3);
  std::uniform_real_distribution<float> depth(0.5f, 8.0f);
  std::bernoulli_distribution hole(0.25);
  cv::Mat d(47, 61, CV_32FC1);
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < d.cols; ++x) d.at<float>(y, x) = hole(random) ? 0.0f : depth(random);
  }
  for (int kernel : {3, 5}) {
    const cv::Mat m = median_filter(d, MedianConfig{kernel});
    for (int y = 0; y < d.rows; ++y) {
      for (int x = 0; x < d.cols; ++x) {
        ASSERT_EQ(m.at<float>(y, x), reference_median(d, y, x, kernel / 2))
            << "kernel " << kernel << " at " << x << "," << y;
      }
    }
  }
}

// NaN is no reading, as 0 is: it stays invalid and takes no part in its neighbours' medians.
TEST(DepthFilters, MedianTreatsNanAsNoReading) {
  cv::Mat d(9, 9, CV_32FC1, cv::Scalar(2.0f));
  d.at<float>(4, 4) = std::numeric_limits<float>::quiet_NaN();
  d.at<float>(4, 5) = 9.0f;
  const cv::Mat m = median_filter(d, MedianConfig{5});
  EXPECT_EQ(m.at<float>(4, 4), 0.0f);
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < d.cols; ++x) EXPECT_FALSE(std::isnan(m.at<float>(y, x))) << x << "," << y;
  }
  EXPECT_EQ(m.at<float>(4, 3), 2.0f);
}

// The per-stage effect on the three conditions, printed for docs/depth.md.
TEST(DepthFilters, ChainImprovesAccuracyAndFillOnSimulatedConditions) {
  const cv::Mat truth = scene_truth();
  const std::vector<std::pair<std::string, std::vector<FilterStage>>> chains = {
      {"none", {}},
      {"range", {RangeConfig{}}},
      {"speckle", {SpeckleConfig{}}},
      {"median5", {MedianConfig{5}}},
      {"temporal", {TemporalConfig{}}},
      {"spatial", {SpatialConfig{}}},
      {"full chain", default_chain()}};
  for (const Condition& condition : kConditions) {
    std::vector<DepthAccuracy> last;
    for (const auto& [name, stages] : chains) {
      DepthFilterChain chain(stages);
      std::mt19937 random(11);
      DepthAccuracy a;
      for (int frame = 0; frame < 8; ++frame)
        a = compare_depth(chain.apply(observe(truth, condition, random)), truth, 0.1);
      std::printf("%-6s %-11s fill %.3f  mae %.4f m  rmse %.4f m  bad(>0.1 m) %.4f\n",
                  condition.name, name.c_str(), a.fill_rate, a.mae_m, a.rmse_m, a.bad_rate);
      last.push_back(a);
    }
    const DepthAccuracy& raw = last.front();
    const DepthAccuracy& full = last.back();
    EXPECT_LT(full.rmse_m, 0.5 * raw.rmse_m) << condition.name;
    EXPECT_LT(full.bad_rate, 0.5 * raw.bad_rate) << condition.name;
    EXPECT_GT(full.fill_rate, raw.fill_rate - 0.02) << condition.name;
  }
}

}  // namespace
}  // namespace minemap::depth
