#include "minemap/slam/frame.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <random>

#include "minemap/slam/dust_filter.hpp"
#include "minemap/slam/pose_optimizer.hpp"
#include "minemap/slam/system.hpp"
#include "synthetic_scene.hpp"

namespace minemap::slam {
namespace {

// A tilted wall 3-4 m away, a box 1.5 m away covering a block of it, and dust specks
// (isolated false near returns) at known pixels.
struct DustyDepth {
  cv::Mat depth = cv::Mat(480, 640, CV_32FC1);
  std::vector<cv::Point> specks{{100, 100}, {300, 50}, {500, 400}, {41, 300}};
  cv::Rect box{200, 200, 120, 100};

  DustyDepth() {
    for (int v = 0; v < depth.rows; ++v) {
      for (int u = 0; u < depth.cols; ++u) depth.at<float>(v, u) = 3.0f + u / 640.0f;
    }
    depth(box).setTo(1.5f);
    for (const cv::Point& s : specks) depth.at<float>(s) = 0.6f;
    depth.at<float>(10, 600) = 0.0f;  // a dropout
  }
};

TEST(DustFilter, FlagsIsolatedNearSpecksAndTheirNeighbours) {
  const DustyDepth scene;
  const DustFilterConfig config;
  for (const cv::Point& s : scene.specks) {
    for (int dv = -1; dv <= 1; ++dv) {
      for (int du = -1; du <= 1; ++du) {
        EXPECT_TRUE(on_dust_speck(scene.depth, s.x + du, s.y + dv, config))
            << s.x + du << "," << s.y + dv;
      }
    }
    EXPECT_FALSE(on_dust_speck(scene.depth, s.x + 3, s.y, config)) << "two pixels away";
  }
}

TEST(DustFilter, KeepsSurfacesOccludingEdgesAndDropouts) {
  const DustyDepth scene;
  const DustFilterConfig config;
  const cv::Rect& b = scene.box;
  // Inside the box, on its edges and corners, and on the wall beside it.
  for (const cv::Point p :
       {cv::Point(b.x + 50, b.y + 50), cv::Point(b.x, b.y + 50), cv::Point(b.x - 1, b.y + 50),
        cv::Point(b.x, b.y), cv::Point(b.x + b.width - 1, b.y + b.height - 1),
        cv::Point(b.x + b.width, b.y + b.height), cv::Point(600, 10), cv::Point(400, 400)}) {
    EXPECT_FALSE(on_dust_speck(scene.depth, p.x, p.y, config)) << p.x << "," << p.y;
  }
  DustFilterConfig off = config;
  off.enabled = false;
  EXPECT_FALSE(on_dust_speck(scene.depth, 100, 100, off));
}

TEST(DustFilter, MakeFrameLeavesOutKeypointsOnSpecks) {
  const DustyDepth scene;
  const PinholeCamera pinhole = test::test_pinhole();
  const RgbdCamera camera = test::test_camera();
  OrbFeatures orb;
  std::vector<cv::Point> pixels = scene.specks;
  pixels.insert(pixels.end(), {{250, 250}, {400, 100}, {196, 250}});
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    orb.keypoints.push_back({Eigen::Vector2f(pixels[i].x, pixels[i].y), 0, 0.0f, 1.0f});
    orb.descriptors.push_back({i, 0, 0, 0});
  }
  const Frame frame = make_frame(0, 0.0, orb, scene.depth, pinhole, camera);
  EXPECT_EQ(frame.rejected_on_dust, static_cast<int>(scene.specks.size()));
  ASSERT_EQ(frame.size(), 3u);
  ASSERT_EQ(frame.descriptors.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(frame.descriptors[k][0], scene.specks.size() + k)
        << "descriptor kept with its keypoint";
    EXPECT_TRUE(frame.features[k].has_depth());
  }
}

TEST(DepthEdges, KeypointsOnOccludingEdgesKeepNoDepth) {
  const DustyDepth scene;
  const PinholeCamera pinhole = test::test_pinhole();
  RgbdCamera camera = test::test_camera();
  camera.edge_depth_jump = 0.05;  // off by default (RgbdCameraConfig)
  camera.edge_window_radius_px = 2;
  const cv::Rect& b = scene.box;
  // Inside the box, on the wall beside it (its depth changes by 0.6 % over the window), two
  // pixels either side of the box's left edge and one below its bottom edge.
  const std::vector<cv::Point> pixels{{b.x + 50, b.y + 50}, {400, 400},
                                      {b.x - 3, 250},       {b.x - 2, 250},
                                      {b.x + 1, b.y + 50},  {250, b.y + b.height + 1}};
  const std::vector<bool> with_depth{true, true, true, false, false, false};
  OrbFeatures orb;
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    orb.keypoints.push_back({Eigen::Vector2f(pixels[i].x, pixels[i].y), 0, 0.0f, 1.0f});
    orb.descriptors.push_back({i, 0, 0, 0});
  }
  const Frame frame = make_frame(0, 0.0, orb, scene.depth, pinhole, camera);
  ASSERT_EQ(frame.size(), pixels.size()) << "edge keypoints stay, as monocular observations";
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    EXPECT_EQ(frame.features[i].has_depth(), with_depth[i]) << pixels[i].x << "," << pixels[i].y;
    EXPECT_EQ(frame.features[i].u_right < 0.0, !with_depth[i]) << i;
  }
  RgbdCamera off = camera;
  off.edge_depth_jump = 0.0;
  const Frame unfiltered = make_frame(0, 0.0, orb, scene.depth, pinhole, off);
  for (const Feature& f : unfiltered.features) EXPECT_TRUE(f.has_depth());
  EXPECT_FALSE(on_depth_edge(scene.depth, 400, 400, 2, 0.05));
  EXPECT_TRUE(on_depth_edge(scene.depth, b.x, b.y, 2, 0.05));
}

TEST(DustFilter, PaintsSpecksOutOfBothImagesBeforeExtraction) {
  DustyDepth scene;
  scene.depth.rowRange(420, 422).colRange(50, 250).setTo(1.0f);  // a cable, two pixels thick
  scene.depth.at<float>(150, 150) = scene.depth.at<float>(151, 151) = 0.7f;  // touching specks
  scene.specks.push_back({150, 150});
  scene.specks.push_back({151, 151});
  cv::Mat gray(scene.depth.size(), CV_8UC1, cv::Scalar(60));
  for (const cv::Point& s : scene.specks) gray.at<std::uint8_t>(s) = 200;
  const cv::Mat speck_mask = find_dust_specks(scene.depth, {});
  EXPECT_EQ(cv::countNonZero(speck_mask), static_cast<int>(scene.specks.size()));
  cv::Mat depth = scene.depth.clone();
  EXPECT_EQ(remove_dust_specks(gray, depth, {}), static_cast<int>(scene.specks.size()));
  for (const cv::Point& s : scene.specks) {
    EXPECT_EQ(gray.at<std::uint8_t>(s), 60);
    EXPECT_EQ(depth.at<float>(s), 0.0f);
  }
  // Everything else, the box and the cable included, is untouched.
  cv::Mat changed;
  cv::compare(depth, scene.depth, changed, cv::CMP_NE);
  EXPECT_EQ(cv::countNonZero(changed), static_cast<int>(scene.specks.size()));
  DustFilterConfig off;
  off.enabled = false;
  EXPECT_EQ(remove_dust_specks(gray, depth, off), 0);
}

// The speck mask equals the rule written out pixel by pixel (a valid depth, at least 5 valid
// 8-neighbours, at most one it is not well in front of) on random depths with dropouts, NaN and
// infinity, near values and borders.
TEST(DustFilter, MaskEqualsThePixelByPixelRule) {
  std::mt19937 random(17);
  std::uniform_real_distribution<float> depth(0.3f, 6.0f);
  std::uniform_int_distribution<int> kind(0, 19);
  cv::Mat d(61, 83, CV_32FC1);
  for (int v = 0; v < d.rows; ++v) {
    for (int u = 0; u < d.cols; ++u) {
      const int k = kind(random);
      d.at<float>(v, u) = k == 0   ? 0.0f
                          : k == 1 ? std::numeric_limits<float>::quiet_NaN()
                          : k == 2 ? std::numeric_limits<float>::infinity()
                          : k < 6  ? 0.5f * depth(random)
                                   : depth(random);
    }
  }
  const DustFilterConfig config;
  const cv::Mat mask = find_dust_specks(d, config);
  const auto valid = [](float z) { return std::isfinite(z) && z > 0.0f; };
  for (int v = 0; v < d.rows; ++v) {
    for (int u = 0; u < d.cols; ++u) {
      bool speck = false;
      if (v > 0 && u > 0 && v + 1 < d.rows && u + 1 < d.cols && valid(d.at<float>(v, u))) {
        int neighbours = 0, not_far = 0;
        for (int dv = -1; dv <= 1; ++dv) {
          for (int du = -1; du <= 1; ++du) {
            const float n = d.at<float>(v + dv, u + du);
            if ((du == 0 && dv == 0) || !valid(n)) continue;
            ++neighbours;
            if (d.at<float>(v, u) >= static_cast<float>(config.near_ratio) * n) ++not_far;
          }
        }
        speck = neighbours >= 5 && not_far <= 1;
      }
      ASSERT_EQ(mask.at<std::uint8_t>(v, u) != 0, speck) << u << "," << v;
    }
  }
}

// A dim, low-contrast texture: the mean grey level is about 12.
io::RgbdFrame dark_frame() {
  std::mt19937 random(5);
  std::uniform_int_distribution<int> level(6, 18);
  cv::Mat small(60, 80, CV_8UC1);
  for (int v = 0; v < small.rows; ++v) {
    for (int u = 0; u < small.cols; ++u)
      small.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(level(random));
  }
  io::RgbdFrame frame;
  cv::resize(small, frame.rgb, cv::Size(640, 480), 0, 0, cv::INTER_NEAREST);
  frame.depth_m = cv::Mat(480, 640, CV_32FC1, cv::Scalar(2.0f));
  return frame;
}

TEST(ContrastNormalization, AppliesOnlyBelowTheMeanLevelAndRaisesTheFeatureCount) {
  const io::RgbdFrame frame = dark_frame();
  SlamConfig off;
  SlamConfig on;
  on.clahe_below_mean = 40.0;
  SlamConfig bright_only;
  bright_only.clahe_below_mean = 5.0;
  const FrameReport plain = SlamSystem(test::test_pinhole(), off).process(frame);
  const FrameReport normalized = SlamSystem(test::test_pinhole(), on).process(frame);
  const FrameReport skipped = SlamSystem(test::test_pinhole(), bright_only).process(frame);
  EXPECT_FALSE(plain.contrast_normalized);
  EXPECT_TRUE(normalized.contrast_normalized);
  EXPECT_FALSE(skipped.contrast_normalized);
  EXPECT_EQ(skipped.features, plain.features);
  EXPECT_GT(normalized.features, plain.features + 100);
}

// A rolling shutter turning 4 degrees per frame interval about the vertical axis, with a
// readout of 0.8 intervals: row v sees the world through row_from_middle(v).
struct RollingShutterRig {
  PinholeCamera pinhole = test::test_pinhole();
  RgbdCamera camera = test::test_camera();
  Eigen::Quaterniond turn{Eigen::AngleAxisd(4.0 * M_PI / 180.0, Eigen::Vector3d::UnitY())};
  double readout_fraction = 0.8;

  [[nodiscard]] Eigen::Quaterniond row_from_middle(double v) const {
    return Eigen::Quaterniond::Identity().slerp((v - 240.0) / 480.0 * readout_fraction, turn);
  }
  // Where a point (middle-row camera frame) is seen: the row it falls on depends on itself.
  [[nodiscard]] Eigen::Vector2d observe(const Eigen::Vector3d& point_middle) const {
    Eigen::Vector2d pixel = camera.project(point_middle);
    for (int i = 0; i < 20; ++i) pixel = camera.project(row_from_middle(pixel.y()) * point_middle);
    return pixel;
  }
  [[nodiscard]] ExposureTiming timing() const { return {{}, turn, readout_fraction}; }
};

TEST(RollingShutter, MakeFrameTurnsKeypointsBackToTheMiddleRowExposure) {
  const RollingShutterRig rig;
  // A wall 3 m in front of the middle row's camera, as the rolling shutter sees it.
  cv::Mat depth(480, 640, CV_32FC1);
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const Eigen::Vector3d ray((u - rig.pinhole.cx) / rig.pinhole.fx,
                                (v - rig.pinhole.cy) / rig.pinhole.fy, 1.0);
      depth.at<float>(v, u) =
          static_cast<float>(3.0 / (rig.row_from_middle(v).inverse() * ray).z());
    }
  }
  std::vector<Eigen::Vector3d> points;
  OrbFeatures orb;
  for (double y = -1.2; y <= 1.2; y += 0.4) {
    for (double x = -1.6; x <= 1.6; x += 0.4) {
      points.emplace_back(x, y, 3.0);
      orb.keypoints.push_back({rig.observe(points.back()).cast<float>(), 0, 0.0f, 1.0f});
      orb.descriptors.push_back({points.size(), 0, 0, 0});
    }
  }
  DustFilterConfig no_dust;
  no_dust.enabled = false;
  RgbdCamera camera = rig.camera;
  camera.dust_filter = no_dust;
  const Frame corrected = make_frame(0, 0.0, orb, depth, rig.pinhole, camera, rig.timing());
  const Frame uncorrected = make_frame(0, 0.0, orb, depth, rig.pinhole, camera);
  ASSERT_EQ(corrected.size(), points.size());
  ASSERT_EQ(uncorrected.size(), points.size());
  double worst_uncorrected_px = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d truth = rig.camera.project(points[i]);
    EXPECT_LT((corrected.features[i].pixel - truth).norm(), 0.01) << i;
    ASSERT_TRUE(corrected.features[i].has_depth());
    EXPECT_NEAR(corrected.features[i].depth_m, 3.0, 0.01) << i;
    worst_uncorrected_px =
        std::max(worst_uncorrected_px, (uncorrected.features[i].pixel - truth).norm());
  }
  EXPECT_GT(worst_uncorrected_px, 8.0) << "the scene must show the rolling shutter";
}

TEST(RollingShutter, CorrectedKeypointsGiveTheMiddleRowPose) {
  const RollingShutterRig rig;
  const test::Scene scene = test::random_scene(300, 11);
  const Rigid3d camera_from_world = test::pose_from(0.05, -0.1, 0.02, {0.1, -0.05, 0.2});
  OrbFeatures orb;
  std::vector<Eigen::Vector3d> seen;
  for (const Eigen::Vector3d& point : scene.points_world) {
    const Eigen::Vector3d p = camera_from_world * point;
    const Eigen::Vector2d pixel = rig.observe(p);
    if (pixel.x() < 1 || pixel.y() < 1 || pixel.x() > 638 || pixel.y() > 478) continue;
    orb.keypoints.push_back({pixel.cast<float>(), 0, 0.0f, 1.0f});
    orb.descriptors.push_back({});
    seen.push_back(point);
  }
  ASSERT_GT(seen.size(), 100u);
  const Rigid3d start = test::pose_from(0.0, 0.0, 0.0, {0.0, 0.0, 0.1}) * camera_from_world;
  auto pose_error_m = [&](const ExposureTiming& timing) {
    const Frame frame = make_frame(0, 0.0, orb, cv::Mat(), rig.pinhole, rig.camera, timing);
    std::vector<PoseObservation> observations;
    for (std::size_t i = 0; i < frame.size(); ++i) {
      observations.push_back({seen[i], frame.features[i].pixel, 0.0, false, 1.0, 1.0});
    }
    PoseOptimizerConfig robust_free;
    robust_free.robust_rounds = 0;
    const PoseOptimizationResult r = optimize_pose(observations, start, rig.camera, robust_free);
    return test::translation_error(r.camera_from_world, camera_from_world);
  };
  EXPECT_LT(pose_error_m(rig.timing()), 1e-4);
  EXPECT_GT(pose_error_m({}), 0.01) << "a global-shutter model is biased";
}

}  // namespace
}  // namespace minemap::slam
