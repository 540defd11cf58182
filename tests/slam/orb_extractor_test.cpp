#include "minemap/slam/orb_extractor.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace minemap::slam {
namespace {

// Random blobs: corners everywhere, at every scale.
cv::Mat textured_image(int width, int height, std::uint64_t seed) {
  cv::Mat image(height, width, CV_8UC1);
  cv::RNG random(seed);
  random.fill(image, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(image, image, cv::Size(5, 5), 1.5);
  for (int i = 0; i < 400; ++i) {
    const cv::Point center(random.uniform(0, width), random.uniform(0, height));
    cv::rectangle(image, center, center + cv::Point(random.uniform(4, 30), random.uniform(4, 30)),
                  cv::Scalar(random.uniform(0, 255)), cv::FILLED);
  }
  return image;
}

TEST(OrbExtractor, SpreadsFeaturesOverTheWholeImage) {
  cv::Mat image = textured_image(640, 480, 1);
  // Make the left half far richer in contrast: without per-cell selection it would win.
  image.colRange(0, 320) = (image.colRange(0, 320) - 128) * 3 + 128;
  image.colRange(320, 640) = (image.colRange(320, 640) - 128) * 0.3 + 128;
  const OrbExtractor extractor(OrbConfig{});
  const OrbFeatures features = extractor.extract(image);
  ASSERT_GT(features.keypoints.size(), 900u);
  ASSERT_EQ(features.keypoints.size(), features.descriptors.size());
  // Every cell of a 4x4 grid gets at least a third of its even share.
  int cells[4][4] = {};
  std::vector<int> per_level(8, 0);
  for (const OrbKeypoint& k : features.keypoints) {
    ++cells[std::min(3, static_cast<int>(k.pixel.y() / 120))]
           [std::min(3, static_cast<int>(k.pixel.x() / 160))];
    ++per_level[static_cast<std::size_t>(k.octave)];
    EXPECT_GE(k.pixel.x(), 0.0f);
    EXPECT_LT(k.pixel.x(), 640.0f);
  }
  const double even = static_cast<double>(features.keypoints.size()) / 16.0;
  for (auto& row : cells) {
    for (int count : row) EXPECT_GT(count, even / 3.0);
  }
  for (int level = 0; level < 8; ++level)
    EXPECT_GT(per_level[static_cast<std::size_t>(level)], 0) << level;
  EXPECT_GT(per_level[0], per_level[7]);  // geometric share per level
}

TEST(OrbExtractor, IsDeterministicAndFindsNothingInABlackImage) {
  const OrbExtractor extractor(OrbConfig{});
  const cv::Mat image = textured_image(640, 480, 2);
  const OrbFeatures a = extractor.extract(image), b = extractor.extract(image);
  ASSERT_EQ(a.keypoints.size(), b.keypoints.size());
  for (std::size_t i = 0; i < a.keypoints.size(); ++i) {
    EXPECT_EQ(a.keypoints[i].pixel, b.keypoints[i].pixel);
    EXPECT_EQ(a.descriptors[i], b.descriptors[i]);
  }
  EXPECT_TRUE(extractor.extract(cv::Mat::zeros(480, 640, CV_8UC1)).keypoints.empty());
  EXPECT_THROW((void)extractor.extract(cv::Mat()), std::exception);
}

TEST(OrbExtractor, DescriptorsSurviveRotationOfTheImage) {
  // A 90-degree turn of the image: the steered descriptor of a corner must match its twin.
  const OrbExtractor extractor(OrbConfig{});
  const cv::Mat image = textured_image(480, 480, 3);
  cv::Mat rotated;
  cv::rotate(image, rotated, cv::ROTATE_90_CLOCKWISE);
  const OrbFeatures a = extractor.extract(image), b = extractor.extract(rotated);
  int paired = 0, matched = 0;
  for (std::size_t i = 0; i < a.keypoints.size(); ++i) {
    if (a.keypoints[i].octave != 0) continue;
    // (x, y) -> (479 - y, x) under a clockwise turn.
    const Eigen::Vector2f expected(479.0f - a.keypoints[i].pixel.y(), a.keypoints[i].pixel.x());
    for (std::size_t j = 0; j < b.keypoints.size(); ++j) {
      if (b.keypoints[j].octave != 0 || (b.keypoints[j].pixel - expected).norm() > 1.0f) continue;
      ++paired;
      matched += hamming_distance(a.descriptors[i], b.descriptors[j]) < 50 ? 1 : 0;
      break;
    }
  }
  ASSERT_GT(paired, 50);
  EXPECT_GT(matched, 0.8 * paired);
}

TEST(HammingDistance, CountsDifferingBits) {
  const Descriptor a{0, 0, 0, 0}, b{0b1011, 0, 1, ~std::uint64_t{0}};
  EXPECT_EQ(hamming_distance(a, a), 0);
  EXPECT_EQ(hamming_distance(a, b), 3 + 1 + 64);
}

}  // namespace
}  // namespace minemap::slam
