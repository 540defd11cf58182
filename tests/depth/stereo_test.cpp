#include <gtest/gtest.h>

#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "minemap/core/error.hpp"
#include "minemap/depth/depth_metrics.hpp"
#include "minemap/depth/depth_stream.hpp"
#include "minemap/depth/filters.hpp"
#include "minemap/depth/stereo_depth.hpp"
#include "minemap/io/image_io.hpp"
#include "support/test_data.hpp"

namespace minemap::depth {
namespace {

// A random texture seen at constant disparity (background) with a nearer square (foreground):
// right(x) = left(x + d). Returns the left-view truth.
struct StereoScene {
  cv::Mat left, right, truth_px;
};

StereoScene make_scene(float background_px, float foreground_px, cv::Rect square) {
  cv::RNG rng(7);
  const cv::Size size(320, 240);
  cv::Mat far_texture(size.height, size.width + 200, CV_8UC1),
      near_texture(size.height, size.width + 200, CV_8UC1);
  rng.fill(far_texture, cv::RNG::UNIFORM, 0, 255);
  rng.fill(near_texture, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(far_texture, far_texture, cv::Size(0, 0), 1.0);
  cv::GaussianBlur(near_texture, near_texture, cv::Size(0, 0), 1.0);
  StereoScene s;
  s.left.create(size, CV_8UC1);
  s.right.create(size, CV_8UC1);
  s.truth_px.create(size, CV_32FC1);
  auto sample = [](const cv::Mat& texture, float x, int y) {
    const int x0 = static_cast<int>(std::floor(x));
    const float f = x - static_cast<float>(x0);
    return (1.0f - f) * texture.at<uchar>(y, x0 + 100) + f * texture.at<uchar>(y, x0 + 101);
  };
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      const bool near_left = square.contains({x, y});
      s.left.at<uchar>(y, x) =
          cv::saturate_cast<uchar>(sample(near_left ? near_texture : far_texture, x, y));
      s.truth_px.at<float>(y, x) = near_left ? foreground_px : background_px;
      // The right view sees the square shifted left by its disparity.
      const bool near_right =
          square.contains({static_cast<int>(std::lround(x + foreground_px)), y});
      const float d = near_right ? foreground_px : background_px;
      s.right.at<uchar>(y, x) =
          cv::saturate_cast<uchar>(sample(near_right ? near_texture : far_texture, x + d, y));
    }
  }
  return s;
}

TEST(StereoMatcher, RecoversAKnownSubpixelDisparity) {
  const StereoScene s = make_scene(12.4f, 12.4f, cv::Rect());
  for (int levels : {16, 32}) {
    StereoMatcherConfig config;
    config.num_disparities = 32;
    config.subpixel_levels = levels;
    StereoMatcher matcher(config);
    const cv::Rect searched(32, 0, 320 - 32, 240);  // SGBM has no range left of x = 32
    const DisparityAccuracy a = compare_disparity(
        matcher.disparity(s.left, s.right)(searched).clone(), s.truth_px(searched).clone());
    EXPECT_GT(a.density, 0.85) << levels;
    EXPECT_LT(a.mae_px, 0.2) << levels;
    EXPECT_LT(a.bad1, 0.01) << levels;
    std::printf("subpixel levels %d: mae %.3f px\n", levels, a.mae_px);
  }
}

TEST(StereoMatcher, LeftRightCheckInvalidatesMismatches) {
  // Background at 8 px, a foreground square at 28 px over x 120..219 of the left view; the
  // right view sees the square at x 92..191.
  cv::Mat left(1, 320, CV_32FC1, cv::Scalar(8.0f)), right(1, 320, CV_32FC1, cv::Scalar(8.0f));
  left.colRange(120, 220).setTo(28.0f);
  right.colRange(92, 192).setTo(28.0f);
  left.colRange(100, 120).setTo(
      8.0f);                   // occluded from the right camera: matches land on the square
  left.at<float>(50) = 20.0f;  // a mismatch
  left.at<float>(300) = 8.4f;  // within the tolerance
  left_right_check(left, right, 1.0f, 320);
  for (int x = 100; x < 120; ++x) EXPECT_EQ(left.at<float>(x), 0.0f) << x;
  EXPECT_EQ(left.at<float>(50), 0.0f);
  EXPECT_EQ(left.at<float>(300), 8.4f);
  EXPECT_EQ(left.at<float>(150), 28.0f);
  EXPECT_EQ(left.at<float>(250), 8.0f);
  // Where the right matcher had no range, a disparity is kept unchecked.
  cv::Mat edge(1, 320, CV_32FC1, cv::Scalar(8.0f));
  left_right_check(edge, cv::Mat(1, 320, CV_32FC1, cv::Scalar(0.0f)), 1.0f, 200);
  EXPECT_EQ(edge.at<float>(100), 0.0f);
  EXPECT_EQ(edge.at<float>(300), 8.0f);
}

TEST(StereoMatcher, ExtendedDisparityReachesCloserObjects) {
  const StereoScene s = make_scene(40.0f, 40.0f, cv::Rect());
  StereoMatcherConfig config;
  config.num_disparities = 32;  // 40 px is out of range
  EXPECT_GT(
      compare_disparity(StereoMatcher(config).disparity(s.left, s.right), s.truth_px).bad1_all,
      0.9);
  config.extended_disparity = true;  // 64 px
  const cv::Rect searched(64, 0, 320 - 64, 240);
  const cv::Mat disparity = StereoMatcher(config).disparity(s.left, s.right);
  EXPECT_LT(compare_disparity(disparity(searched).clone(), s.truth_px(searched).clone()).bad1_all,
            0.1);
}

TEST(StereoMatcher, RejectsBadConfigurations) {
  StereoMatcherConfig config;
  config.num_disparities = 50;
  EXPECT_THROW(StereoMatcher{config}, InputError);
  config = {};
  config.block_size = 4;
  EXPECT_THROW(StereoMatcher{config}, InputError);
  config = {};
  config.subpixel_levels = 8;
  EXPECT_THROW(StereoMatcher{config}, InputError);
  config = {};
  config.left_right_downscale = 3;
  EXPECT_THROW(StereoMatcher{config}, InputError);
  StereoMatcher matcher{StereoMatcherConfig{}};
  EXPECT_THROW((void)matcher.disparity(cv::Mat(10, 10, CV_8UC1), cv::Mat(10, 12, CV_8UC1)),
               InputError);
}

TEST(StereoDepth, RectifiedPairGivesFocalTimesBaselineOverDisparity) {
  const StereoScene s = make_scene(16.0f, 16.0f, cv::Rect());
  PinholeCamera camera;
  camera.width = 320;
  camera.height = 240;
  camera.fx = camera.fy = 300.0;
  camera.cx = 159.5;
  camera.cy = 119.5;
  const io::StereoPair pair{camera, camera,
                            Rigid3d(Eigen::Quaterniond::Identity(), {-0.075, 0.0, 0.0})};
  StereoDepthConfig config;
  config.matcher.num_disparities = 32;
  StereoDepth stereo(pair, config);
  EXPECT_NEAR(stereo.baseline_m(), 0.075, 1e-9);
  const StereoDepth::Frame frame = stereo.compute(s.left, s.right);
  cv::Mat truth(s.truth_px.size(), CV_32FC1, cv::Scalar(300.0 * 0.075 / 16.0));
  const DepthAccuracy a = compare_depth(frame.depth_m, truth, 0.02);
  EXPECT_GT(a.fill_rate, 0.8);
  EXPECT_LT(a.mae_m, 0.01);
  EXPECT_THROW((void)stereo.compute(cv::Mat(100, 100, CV_8UC1), cv::Mat(100, 100, CV_8UC1)),
               InputError);
}

io::StereoPair test_pair() {
  PinholeCamera camera;
  camera.width = 320;
  camera.height = 240;
  camera.fx = camera.fy = 300.0;
  camera.cx = 159.5;
  camera.cy = 119.5;
  return {camera, camera, Rigid3d(Eigen::Quaterniond::Identity(), {-0.075, 0.0, 0.0})};
}

// A square approaching the camera over the frames.
StereoScene stream_frame(int frame) {
  return make_scene(12.0f, 20.0f + 2.0f * static_cast<float>(frame),
                    cv::Rect(100 + 4 * frame, 70, 90, 80));
}

TEST(DepthStream, FramesInFlightGiveExactlyTheSequentialResultsInOrder) {
  constexpr int kFrames = 7;
  StereoDepthConfig stereo_config;
  stereo_config.matcher.num_disparities = 48;
  // Sequential reference: one frame at a time.
  StereoDepth stereo(test_pair(), stereo_config);
  DepthFilterChain chain(default_chain());
  std::vector<cv::Mat> expected_disparity, expected_filtered;
  for (int i = 0; i < kFrames; ++i) {
    const StereoScene s = stream_frame(i);
    const StereoDepth::Frame frame = stereo.compute(s.left, s.right);
    expected_disparity.push_back(frame.disparity_px);
    expected_filtered.push_back(chain.apply(frame.depth_m).clone());
  }
  for (const int in_flight : {1, 2, 3}) {
    DepthStreamConfig config;
    config.stereo = stereo_config;
    config.frames_in_flight = in_flight;
    DepthStream stream(test_pair(), config);
    int read = 0;
    std::vector<DepthStreamResult> results;
    stream.run(
        [&]() -> std::optional<StereoInput> {
          if (read == kFrames) return std::nullopt;
          const StereoScene s = stream_frame(read++);
          return StereoInput{s.left, s.right};
        },
        [&](DepthStreamResult r) { results.push_back(std::move(r)); });
    ASSERT_EQ(results.size(), static_cast<std::size_t>(kFrames));
    for (int i = 0; i < kFrames; ++i) {
      const DepthStreamResult& r = results[static_cast<std::size_t>(i)];
      EXPECT_EQ(r.index, static_cast<std::size_t>(i));
      EXPECT_EQ(cv::norm(r.stereo.disparity_px, expected_disparity[i], cv::NORM_INF), 0.0)
          << "in flight " << in_flight << ", frame " << i;
      EXPECT_EQ(cv::norm(r.filtered_m, expected_filtered[i], cv::NORM_INF), 0.0)
          << "in flight " << in_flight << ", frame " << i;
    }
    // And the depth is right: f * B / d of the scene, on most pixels of the last frame (the
    // 48 px band at the left edge, 15 %, has no match).
    const StereoScene last = stream_frame(kFrames - 1);
    cv::Mat truth_m;
    cv::divide(300.0 * 0.075, last.truth_px, truth_m);
    const DepthAccuracy a = compare_depth(results.back().filtered_m, truth_m, 0.05);
    EXPECT_GT(a.fill_rate, 0.75);
    EXPECT_LT(a.mae_m, 0.03);
  }
}

TEST(DepthStream, SourceErrorsPropagateAndBadConfigurationsAreRejected) {
  DepthStreamConfig config;
  config.stereo.matcher.num_disparities = 48;
  DepthStream stream(test_pair(), config);
  EXPECT_THROW(stream.run(
                   []() -> std::optional<StereoInput> {
                     return StereoInput{cv::Mat(10, 10, CV_8UC1), cv::Mat(10, 10, CV_8UC1)};
                   },
                   [](DepthStreamResult) {}),
               InputError);  // wrong image size for the calibration
  config.frames_in_flight = 0;
  EXPECT_THROW(DepthStream(test_pair(), config), InputError);
}

// The Middlebury 2006 Aloe pair: GT disparity in pixels at this full size (0 = unknown).
struct AloeFigures {
  DisparityAccuracy opencv_default, ours_without_lr, ours, ours_second_pass, ours_filtered,
      opencv_engine;
};
constexpr int kRange = 224;  // the truth reaches 211 px

AloeFigures aloe_figures(const std::filesystem::path& data) {
  const cv::Mat left = io::read_gray_image(data / "aloeL.jpg");
  const cv::Mat right = io::read_gray_image(data / "aloeR.jpg");
  const cv::Mat truth = io::read_gray_image(data / "aloeGT.png");
  AloeFigures f;
  {
    // OpenCV SGBM with its default parameters, only the range widened to cover the scene.
    const cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(0, kRange);
    cv::Mat fixed_point, disparity;
    sgbm->compute(left, right, fixed_point);
    fixed_point.convertTo(disparity, CV_32F, 1.0 / 16.0);
    cv::threshold(disparity, disparity, 0.0, 0.0, cv::THRESH_TOZERO);
    f.opencv_default = compare_disparity(disparity, truth);
  }
  StereoMatcherConfig config;
  config.num_disparities = kRange;
  config.left_right_check = false;
  f.ours_without_lr = compare_disparity(StereoMatcher(config).disparity(left, right), truth);
  config.left_right_check = true;
  const cv::Mat disparity = StereoMatcher(config).disparity(left, right);
  f.ours = compare_disparity(disparity, truth);
  config.left_right_downscale = 1;
  f.ours_second_pass = compare_disparity(StereoMatcher(config).disparity(left, right), truth);
  // The former default: OpenCV's 3-way SGBM for the left view, uniqueness 10, block-SAD 1/32.
  config.left_right_downscale = 2;
  config.own_sgm = false;
  config.uniqueness_ratio = 10;
  f.opencv_engine = compare_disparity(StereoMatcher(config).disparity(left, right), truth);
  // The depth filters on depth = 1 / disparity (any f * B), converted back for the comparison.
  SpatialConfig spatial;
  spatial.max_hole_px = 32;  // Aloe is 1282 px wide, twice the 640 px the default is sized for
  DepthFilterChain chain({MedianConfig{5}, SpeckleConfig{}, spatial});
  f.ours_filtered = compare_disparity(
      disparity_to_depth(chain.apply(disparity_to_depth(disparity, 1.0, 1.0)), 1.0, 1.0), truth);
  return f;
}

void print(const char* label, const DisparityAccuracy& a) {
  std::printf(
      "aloe %-22s density %.3f  bad1 %.3f  bad2 %.3f  (missing as bad: %.3f %.3f)  mae %.3f px\n",
      label, a.density, a.bad1, a.bad2, a.bad1_all, a.bad2_all, a.mae_px);
}

TEST(StereoMatcher, MiddleburyAloeFewerBadPixelsThanOpenCvDefaults) {
  MINEMAP_REQUIRE_DATA(data, "middlebury2006_aloe_via_opencv");
  const AloeFigures f = aloe_figures(data);
  print("opencv sgbm defaults", f.opencv_default);
  print("ours, no LR check", f.ours_without_lr);
  print("ours", f.ours);
  print("ours, full-res LR check", f.ours_second_pass);
  print("ours + median/speckle/spatial", f.ours_filtered);
  print("ours, OpenCV SGBM engine", f.opencv_engine);
  EXPECT_LT(f.ours.bad1, f.opencv_default.bad1);
  EXPECT_LT(f.ours.bad2, f.opencv_default.bad2);
  EXPECT_LT(f.ours.bad2, f.ours_without_lr.bad2);  // the check removes mismatches
  EXPECT_LT(f.ours_second_pass.bad2, f.ours_without_lr.bad2);
  EXPECT_LT(f.ours_filtered.bad2, f.opencv_default.bad2);
  EXPECT_GE(f.ours_filtered.density, f.opencv_default.density);
  // Our SGM (the default) against the former OpenCV engine: no more bad pixels, within a
  // point of its density.
  EXPECT_LE(f.ours.bad1, f.opencv_engine.bad1);
  EXPECT_LE(f.ours.bad2, f.opencv_engine.bad2);
  EXPECT_GT(f.ours.density, f.opencv_engine.density - 0.01);
}

// Our SGM against OpenCV's 5-path SGBM, which it follows (same cost, paths, penalties and
// left-right test): on a textured slanted plane both find the truth to the same accuracy.
TEST(SemiGlobalMatcher, MatchesOpenCvsFivePathSgbmOnASlantedPlane) {
  cv::RNG rng(5);
  cv::Mat texture(200, 400 + 100, CV_8UC1);
  rng.fill(texture, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(texture, texture, cv::Size(0, 0), 1.2);
  cv::Mat left(200, 400, CV_8UC1), right(200, 400, CV_8UC1), truth(200, 400, CV_32FC1);
  for (int y = 0; y < left.rows; ++y) {
    const int d = 10 + 30 * y / left.rows;
    for (int x = 0; x < left.cols; ++x) {
      left.at<uchar>(y, x) = texture.at<uchar>(y, x + 32);
      right.at<uchar>(y, x) = texture.at<uchar>(y, x + 32 + d);
      truth.at<float>(y, x) = static_cast<float>(d);
    }
  }
  SgmConfig config;
  config.num_disparities = 48;
  config.stripe_rows = 60;       // several stripes
  config.diagonal_paths = true;  // OpenCV's five paths
  SemiGlobalMatcher ours(config);
  const cv::Rect searched(48, 0, 400 - 48, 200);
  const DisparityAccuracy a =
      compare_disparity(ours.compute(left, right)(searched).clone(), truth(searched).clone());
  const cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(0, 48, 5, config.p1, config.p2, 1, 63,
                                                              10, 0, 0, cv::StereoSGBM::MODE_SGBM);
  cv::Mat fixed_point, theirs;
  sgbm->compute(left, right, fixed_point);
  fixed_point.convertTo(theirs, CV_32F, 1.0 / 16.0);
  cv::threshold(theirs, theirs, 0.0, 0.0, cv::THRESH_TOZERO);
  const DisparityAccuracy b = compare_disparity(theirs(searched).clone(), truth(searched).clone());
  std::printf(
      "slanted plane: ours density %.3f mae %.3f px, OpenCV SGBM density %.3f mae %.3f px\n",
      a.density, a.mae_px, b.density, b.mae_px);
  EXPECT_GT(a.density, 0.97);
  EXPECT_LT(a.bad1, 0.005);
  EXPECT_LT(a.mae_px, b.mae_px * 1.1 + 0.01);
  EXPECT_THROW(SemiGlobalMatcher(SgmConfig{50}), InputError);
  EXPECT_THROW((void)ours.compute(left, right.colRange(0, 300).clone()), InputError);
}

}  // namespace
}  // namespace minemap::depth
