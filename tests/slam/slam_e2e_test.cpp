// End to end: the SLAM system on the first frames of TUM fr1_rpy, and the CLI on good and
// bad input (missing folder, duplicate time stamp, black frames, frames without depth).

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "minemap/eval/trajectory_metrics.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/ply.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/slam/system.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::slam {
namespace {

namespace fs = std::filesystem;

constexpr const char* kRpy = "tum_rgbd_freiburg1_rpy";

SlamConfig tum_config() { return tum_freiburg1_config(); }

double ape_rmse(const Trajectory& reference, const Trajectory& estimate) {
  eval::ApeConfig config;
  config.alignment = eval::Alignment::kSe3;
  return eval::compute_ape(reference, estimate, config).statistics.rmse;
}

// The whole 300-frame subset of fr1_rpy (fast roll, pitch and yaw with motion blur) with the
// defaults: every frame tracked, APE within the bound of 0.025 m.
TEST(SlamEndToEnd, TracksFr1RpyWithinTheApeBound) {
  MINEMAP_REQUIRE_DATA(data, kRpy);
  const io::TumDataset dataset = io::TumDataset::open(data);
  SlamSystem system(io::tum_freiburg1_rig().depth_camera, tum_config());
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    const FrameReport report = system.process(dataset.load(i));
    EXPECT_TRUE(report.state == TrackingState::kTracked ||
                report.state == TrackingState::kRelocalized)
        << i;
    if (i + 1 == 100) {
      // Measured 0.0142 m (docs/slam.md); the bound leaves room for platform differences.
      EXPECT_LT(ape_rmse(*dataset.groundtruth(), system.trajectory()), 0.025);
    }
  }
  const Trajectory trajectory = system.trajectory();
  ASSERT_EQ(trajectory.size(), dataset.size());
  // Measured 0.0138 m over the 300 frames.
  EXPECT_LT(ape_rmse(*dataset.groundtruth(), trajectory), 0.025);
  EXPECT_TRUE(system.map().invariant_violations().empty());
  EXPECT_GT(system.map().keyframes().size(), 10u);
}

// Without the rolling-shutter correction the same run is markedly worse: the correction,
// not chance, carries the figure above.
TEST(SlamEndToEnd, RollingShutterCorrectionImprovesFr1Rpy) {
  MINEMAP_REQUIRE_DATA(data, kRpy);
  const io::TumDataset dataset = io::TumDataset::open(data);
  SlamConfig global_shutter = tum_config();
  global_shutter.rolling_shutter_readout_s = 0.0;
  SlamSystem corrected(io::tum_freiburg1_rig().depth_camera, tum_config());
  SlamSystem uncorrected(io::tum_freiburg1_rig().depth_camera, global_shutter);
  for (std::size_t i = 0; i < 100; ++i) {
    const io::RgbdFrame frame = dataset.load(i);
    (void)corrected.process(frame);
    (void)uncorrected.process(frame);
  }
  const double with = ape_rmse(*dataset.groundtruth(), corrected.trajectory());
  const double without = ape_rmse(*dataset.groundtruth(), uncorrected.trajectory());
  EXPECT_LT(with, 0.8 * without) << with << " vs " << without;
}

// Frames 10-14 lose their depth or go black; every frame must still be reported, and the
// run must carry on afterwards (tracked or relocalized).
void run_with_damage(bool black) {
  MINEMAP_REQUIRE_DATA(data, kRpy);
  const io::TumDataset dataset = io::TumDataset::open(data);
  SlamSystem system(io::tum_freiburg1_rig().depth_camera, tum_config());
  for (std::size_t i = 0; i < 30; ++i) {
    io::RgbdFrame frame = dataset.load(i);
    if (i >= 10 && i < 15) {
      frame.depth_m.setTo(0.0f);
      if (black) frame.rgb.setTo(cv::Scalar(0, 0, 0));
    }
    const FrameReport report = system.process(frame);
    const bool has_pose =
        report.state == TrackingState::kTracked || report.state == TrackingState::kRelocalized;
    if (i < 10 || i >= 20) {
      EXPECT_TRUE(has_pose) << "frame " << i << " " << to_string(report.state);
    }
    if (black && i >= 10 && i < 15) {
      EXPECT_EQ(report.state, TrackingState::kLost) << i;
    }
  }
  EXPECT_EQ(system.reports().size(), 30u);
  EXPECT_TRUE(system.map().invariant_violations().empty());
}

TEST(SlamEndToEnd, FramesWithoutDepthDoNotEndTheRun) { run_with_damage(false); }
TEST(SlamEndToEnd, BlackFramesAreReportedLostThenRelocalized) { run_with_damage(true); }

TEST(SlamCli, WritesTrajectoryKeyframesReportAndMap) {
  MINEMAP_REQUIRE_DATA(data, kRpy);
  const fs::path out = test::scratch_dir() / "out";
  const test::CliResult r =
      test::run_cli("slam --dataset " + data.string() + " --camera tum-fr1 --out " + out.string() +
                    " --max-frames 40");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("slam: frame 40/40"), std::string::npos) << r.output;
  EXPECT_EQ(io::read_tum_trajectory(out / "trajectory.txt").size(), 40u);
  EXPECT_GE(io::read_tum_trajectory(out / "keyframes.txt").size(), 1u);
  EXPECT_GT(io::read_ply(out / "map.ply").size(), 500u);
  std::ifstream json_file(out / "tracking.json");
  const nlohmann::json report = nlohmann::json::parse(json_file);
  ASSERT_EQ(report["frames"].size(), 40u);
  EXPECT_EQ(report["frames"][0]["state"], "tracked");
  EXPECT_TRUE(report["frames"][5]["ms"].contains("extraction"));
  EXPECT_EQ(report["summary"]["states"]["tracked"], 40);
  // The camera the run took, and the weight derived from it (the Kinect's depth is not
  // synchronized with its colour).
  EXPECT_EQ(report["summary"]["camera"]["source"], "tum-fr1");
  EXPECT_DOUBLE_EQ(report["summary"]["camera"]["stereo_weight"].get<double>(), 0.1);
  EXPECT_DOUBLE_EQ(report["summary"]["camera"]["readout_s"].get<double>(), 0.024);
}

TEST(SlamCli, MissingDatasetIsBadInput) {
  const test::CliResult r =
      test::run_cli("slam --dataset /nonexistent/minemap --out /tmp/minemap-x");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("/nonexistent/minemap"), std::string::npos) << r.output;
}

void write_frames(const fs::path& dir, int n, bool duplicate_stamp) {
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  std::ofstream rgb(dir / "rgb.txt"), depth(dir / "depth.txt");
  for (int i = 0; i < n; ++i) {
    const std::string stamp = std::to_string(100.0 + (duplicate_stamp && i == 2 ? 1 : i) * 0.033);
    cv::imwrite((dir / "rgb" / (std::to_string(i) + ".png")).string(),
                cv::Mat::zeros(480, 640, CV_8UC3));
    cv::imwrite((dir / "depth" / (std::to_string(i) + ".png")).string(),
                cv::Mat::zeros(480, 640, CV_16UC1));
    rgb << stamp << " rgb/" << i << ".png\n";
    depth << stamp << " depth/" << i << ".png\n";
  }
}

TEST(SlamCli, DuplicateTimestampIsReportedWithFileAndLine) {
  const fs::path dir = test::scratch_dir();
  write_frames(dir / "data", 4, true);
  const test::CliResult r = test::run_cli("slam --dataset " + (dir / "data").string() +
                                          " --camera tum-fr1 --out " + (dir / "out").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("rgb.txt:"), std::string::npos) << r.output;
}

TEST(SlamCli, AllBlackSequenceFailsWithAClearMessageAndAReport) {
  const fs::path dir = test::scratch_dir();
  write_frames(dir / "data", 3, false);
  const test::CliResult r = test::run_cli("slam --dataset " + (dir / "data").string() +
                                          " --camera tum-fr1 --out " + (dir / "out").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("no frame had enough features with depth"), std::string::npos)
      << r.output;
  std::ifstream json_file(dir / "out" / "tracking.json");
  const nlohmann::json report = nlohmann::json::parse(json_file);
  ASSERT_EQ(report["frames"].size(), 3u);
  EXPECT_EQ(report["frames"][1]["state"], "not_initialized");
}

}  // namespace
}  // namespace minemap::slam
