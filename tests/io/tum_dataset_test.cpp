#include "minemap/io/tum_dataset.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "minemap/core/error.hpp"
#include "minemap/io/image_io.hpp"
#include "support/test_data.hpp"
#include "test_files.hpp"

namespace minemap::io {
namespace {

using test::expect_input_error;
using test::write_file;

TEST(TumList, ParsesCommentsAndRejectsMalformedLines) {
  const auto dir = test::scratch_dir();
  write_file(dir / "rgb.txt",
             "# color images\n# timestamp filename\n1.0 rgb/1.png\n\n2.0 rgb/2.png # note\n");
  const auto entries = read_tum_list(dir / "rgb.txt");
  ASSERT_EQ(entries.size(), 2u);
  EXPECT_EQ(entries[1].relative_path, "rgb/2.png");
  write_file(dir / "bad.txt", "1.0 rgb/1.png\n2.0\n");
  expect_input_error([&] { (void)read_tum_list(dir / "bad.txt"); },
                     {"bad.txt:2", "expected 2 fields"});
  write_file(dir / "nonmono.txt", "2.0 a.png\n1.0 b.png\n");
  expect_input_error([&] { (void)read_tum_list(dir / "nonmono.txt"); },
                     {"nonmono.txt:2", "not after"});
  write_file(dir / "nan.txt", "nan a.png\n");
  expect_input_error([&] { (void)read_tum_list(dir / "nan.txt"); }, {"nan.txt:1", "timestamp"});
  expect_input_error([&] { (void)read_tum_list(dir / "missing.txt"); },
                     {"missing.txt", "not found"});
}

TEST(TumAssociation, GreedyClosestPairsWithinMaximum) {
  const std::vector<TumListEntry> rgb = {{1.00, "a"}, {1.05, "b"}, {1.10, "c"}, {2.00, "d"}};
  const std::vector<TumListEntry> depth = {{1.01, "A"}, {1.04, "B"}, {1.115, "C"}, {3.00, "D"}};
  const auto matches = associate(rgb, depth, 0.02);
  ASSERT_EQ(matches.size(), 3u);
  EXPECT_EQ(matches[0].rgb_index, 0u);
  EXPECT_EQ(matches[0].depth_index, 0u);
  EXPECT_EQ(matches[1].depth_index, 1u);
  EXPECT_EQ(matches[2].depth_index, 2u);
  EXPECT_TRUE(associate(rgb, depth, 0.001).empty());
}

TEST(TumDataset, RealFreiburg1RpyAssociatesAndLoads) {
  MINEMAP_REQUIRE_DATA(folder, "tum_rgbd_freiburg1_rpy");
  const TumDataset dataset = TumDataset::open(folder);
  EXPECT_GE(dataset.size(), 290u);
  EXPECT_LE(dataset.size(), 300u);
  ASSERT_TRUE(dataset.groundtruth().has_value());
  EXPECT_EQ(dataset.groundtruth()->size(), 2742u);
  const RgbdFrame frame = dataset.load(0);
  EXPECT_EQ(frame.rgb.cols, 640);
  EXPECT_EQ(frame.depth_m.rows, 480);
  EXPECT_LT(std::abs(frame.timestamp_s - frame.depth_timestamp_s), 0.02);
  double max_depth = 0;
  cv::minMaxLoc(frame.depth_m, nullptr, &max_depth);
  EXPECT_GT(max_depth, 0.5);
  EXPECT_LT(max_depth, 13.1);  // 16-bit / 5000
}

class TumDatasetErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = test::scratch_dir();
    write_file(dir / "rgb.txt", "1.0 rgb/1.png\n");
    write_file(dir / "depth.txt", "1.001 depth/1.png\n");
    std::filesystem::create_directories(dir / "rgb");
    std::filesystem::create_directories(dir / "depth");
    cv::imwrite((dir / "rgb/1.png").string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(10, 20, 30)));
  }
  std::filesystem::path dir;
};

TEST_F(TumDatasetErrors, EightBitDepthIsRejected) {
  cv::imwrite((dir / "depth/1.png").string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(7)));
  const TumDataset dataset = TumDataset::open(dir);
  expect_input_error([&] { (void)dataset.load(0); }, {"depth/1.png", "8-bit, expected 16-bit"});
}

TEST_F(TumDatasetErrors, SizeMismatchIsRejected) {
  cv::imwrite((dir / "depth/1.png").string(), cv::Mat(24, 32, CV_16UC1, cv::Scalar(5000)));
  const TumDataset dataset = TumDataset::open(dir);
  expect_input_error([&] { (void)dataset.load(0); }, {"depth/1.png", "32x24", "64x48"});
}

TEST_F(TumDatasetErrors, TruncatedPngIsRejected) {
  cv::imwrite((dir / "depth/1.png").string(), cv::Mat(48, 64, CV_16UC1, cv::Scalar(5000)));
  std::filesystem::resize_file(dir / "depth/1.png", 60);
  const TumDataset dataset = TumDataset::open(dir);
  expect_input_error([&] { (void)dataset.load(0); }, {"depth/1.png", "cannot decode"});
}

TEST_F(TumDatasetErrors, MissingImageIsNamed) {
  const TumDataset dataset = TumDataset::open(dir);
  expect_input_error([&] { (void)dataset.load(0); }, {"depth/1.png", "not found"});
}

TEST_F(TumDatasetErrors, DepthScaleConvertsToMetres) {
  cv::imwrite((dir / "depth/1.png").string(), cv::Mat(48, 64, CV_16UC1, cv::Scalar(12500)));
  const RgbdFrame frame = TumDataset::open(dir).load(0);
  EXPECT_FLOAT_EQ(frame.depth_m.at<float>(3, 4), 2.5f);
}

TEST_F(TumDatasetErrors, EmptySequenceAndMissingFolder) {
  write_file(dir / "depth.txt", "# nothing\n");
  expect_input_error([&] { (void)TumDataset::open(dir); }, {"empty sequence"});
  expect_input_error([&] { (void)TumDataset::open(dir / "nope"); }, {"nope", "not found"});
}

TEST(DepthPng, RoundTripThroughU16) {
  cv::Mat depth(4, 4, CV_32FC1, cv::Scalar(1.2345f));
  depth.at<float>(0, 0) = 0.0f;
  depth.at<float>(1, 1) = std::numeric_limits<float>::quiet_NaN();
  const cv::Mat raw = depth_to_u16(depth, 5000.0);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 0), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(1, 1), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(2, 2), 6173);
}

TEST(DepthPng, DepthBeyondTheLargestUnitIsNoReadingNotAWall) {
  // At 5000 units per metre the largest storable depth is 65535 / 5000 = 13.107 m.
  const std::vector<float> depths_m = {
      13.1069f, 13.107f, 13.1072f, 13.2f, 20.0f, 1e9f, std::numeric_limits<float>::infinity(),
      -2.0f};
  cv::Mat depth(1, static_cast<int>(depths_m.size()), CV_32FC1);
  for (std::size_t i = 0; i < depths_m.size(); ++i)
    depth.at<float>(0, static_cast<int>(i)) = depths_m[i];
  const cv::Mat raw = depth_to_u16(depth, 5000.0);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 0), 65535);  // 65534.5 rounds to the last unit
  EXPECT_EQ(raw.at<std::uint16_t>(0, 1), 65535);
  for (int i = 2; i < raw.cols; ++i) EXPECT_EQ(raw.at<std::uint16_t>(0, i), 0) << depths_m[i];
  // The same limit at another scale: 1000 units per metre stores up to 65.535 m.
  cv::Mat far(1, 2, CV_32FC1);
  far.at<float>(0, 0) = 65.5f;
  far.at<float>(0, 1) = 65.6f;
  const cv::Mat mm = depth_to_u16(far, 1000.0);
  EXPECT_EQ(mm.at<std::uint16_t>(0, 0), 65500);
  EXPECT_EQ(mm.at<std::uint16_t>(0, 1), 0);
}

}  // namespace
}  // namespace minemap::io
