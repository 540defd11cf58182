// The CLI as a user meets it: exit codes, one-line errors, JSON, plots, outputs.

#include "support/cli.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "minemap/io/ply.hpp"
#include "support/test_data.hpp"

namespace minemap::test {
namespace {

void write(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }

TEST(Cli, HelpAndUsageErrors) {
  EXPECT_EQ(run_cli("--help").exit_code, 0);
  EXPECT_EQ(run_cli("eval ape --help").exit_code, 0);
  EXPECT_EQ(run_cli("").exit_code, 2);
  EXPECT_EQ(run_cli("no-such-command").exit_code, 2);
  EXPECT_EQ(run_cli("eval ape onlyone").exit_code, 2);
  EXPECT_EQ(run_cli("eval ape a b --align sideways").exit_code, 2);
}

TEST(Cli, BadTrajectoryGivesOneLineErrorNamingFileAndLine) {
  const auto dir = scratch_dir();
  write(dir / "gt.txt", "1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n3 0 0 0 0 0 0 1\n");
  write(dir / "bad.txt", "1 0 0 0 0 0 0 1\n2 0 0 0 0 0 nan 1\n");
  const CliResult r =
      run_cli("eval ape " + (dir / "gt.txt").string() + " " + (dir / "bad.txt").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("bad.txt:2"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
}

TEST(Cli, EvalApeJsonAndPlotOnRealData) {
  MINEMAP_REQUIRE_DATA(folder, "tum_rgbd_freiburg1_xyz");
  const auto dir = scratch_dir();
  const std::string args = "eval ape " + (folder / "groundtruth.txt").string() + " " +
                           (folder / "estimates/orb_slam2_rgbd/CameraTrajectory.txt").string() +
                           " --align se3 --json --plot " + (dir / "ape.png").string();
  const CliResult r = run_cli(args);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output);
  for (const char* key : {"rmse", "mean", "median", "std", "min", "max", "sse", "pairs"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_NEAR(j["rmse"].get<double>(), 0.0099, 0.0006);
  const cv::Mat plot = cv::imread((dir / "ape.png").string());
  EXPECT_FALSE(plot.empty());
  const CliResult svg =
      run_cli("eval rpe " + (folder / "groundtruth.txt").string() + " " +
              (folder / "estimates/orb_slam2_rgbd/CameraTrajectory.txt").string() +
              " --delta 1 --delta-unit m --plot " + (dir / "rpe.svg").string());
  ASSERT_EQ(svg.exit_code, 0) << svg.output;
  EXPECT_TRUE(std::filesystem::file_size(dir / "rpe.svg") > 1000);
}

TEST(Cli, CloudFuseOnRealFreiburg1Rpy) {
  MINEMAP_REQUIRE_DATA(folder, "tum_rgbd_freiburg1_rpy");
  const auto dir = scratch_dir();
  const CliResult r =
      run_cli("cloud fuse --dataset " + folder.string() + " --camera tum-fr1" +
              " --every 30 --stride 4 --voxel 0.02 --out " + (dir / "cloud.ply").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const PointCloud cloud = io::read_ply(dir / "cloud.ply");
  EXPECT_GT(cloud.size(), 10000u);
  EXPECT_TRUE(cloud.has_colors());
  const CliResult c =
      run_cli("cloud convert " + (dir / "cloud.ply").string() + " " + (dir / "cloud.pcd").string());
  EXPECT_EQ(c.exit_code, 0) << c.output;
}

TEST(Cli, ReadmeRpeInMetresWithAllPairsOnRealData) {
  MINEMAP_REQUIRE_DATA(folder, "tum_rgbd_freiburg1_xyz");
  const std::string files = (folder / "groundtruth.txt").string() + " " +
                            (folder / "estimates/orb_slam2_rgbd/CameraTrajectory.txt").string();
  for (const char* pairs : {" --all-pairs", ""}) {
    const CliResult r = run_cli("eval rpe " + files + " --delta 1 --delta-unit m --json" + pairs);
    ASSERT_EQ(r.exit_code, 0) << pairs << ": " << r.output;
    const nlohmann::json j = nlohmann::json::parse(r.output);
    EXPECT_GT(j["pairs"].get<int>(), 0) << pairs;
    EXPECT_GT(j["rmse"].get<double>(), 0.0) << pairs;
    EXPECT_LT(j["rmse"].get<double>(), 0.1) << pairs;  // ORB-SLAM2 drifts cm per metre here
  }
}

TEST(Cli, CloudConvertOfTruncatedFileFailsAndWritesNothing) {
  const auto dir = scratch_dir();
  write(dir / "t.ply",
        "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n1 2 3\n");
  const CliResult r =
      run_cli("cloud convert " + (dir / "t.ply").string() + " " + (dir / "out.ply").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("t.ply"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir / "out.ply"));
}

TEST(Cli, EightBitDepthInADatasetFailsNamingTheImage) {
  const auto dir = scratch_dir();
  std::filesystem::create_directories(dir / "seq/rgb");
  std::filesystem::create_directories(dir / "seq/depth");
  write(dir / "seq/rgb.txt", "1.0 rgb/1.png\n");
  write(dir / "seq/depth.txt", "1.0 depth/1.png\n");
  write(dir / "seq/groundtruth.txt", "0.99 0 0 0 0 0 0 1\n1.01 0 0 0 0 0 0 1\n");
  cv::imwrite((dir / "seq/rgb/1.png").string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
  cv::imwrite((dir / "seq/depth/1.png").string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(9)));
  const CliResult r = run_cli("cloud fuse --dataset " + (dir / "seq").string() +
                              " --camera tum-fr1 --out " + (dir / "cloud.ply").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("depth/1.png: depth image is 8-bit, expected 16-bit"), std::string::npos)
      << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "cloud.ply"));
}

TEST(Cli, PlotWithUnknownExtensionFails) {
  const auto dir = scratch_dir();
  write(dir / "gt.txt", "1 0 0 0 0 0 0 1\n2 1 0 0 0 0 0 1\n3 1 1 0 0 0 0 1\n4 0 1 1 0 0 0 1\n");
  const CliResult r = run_cli("eval ape " + (dir / "gt.txt").string() + " " +
                              (dir / "gt.txt").string() + " --plot " + (dir / "plot.bmp").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("plot.bmp"), std::string::npos) << r.output;
}

TEST(Cli, MissingDatasetFolderIsBadInput) {
  const CliResult r = run_cli("cloud fuse --dataset /no/such/folder --out /tmp/x.ply");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("/no/such/folder: recording folder not found"), std::string::npos)
      << r.output;
}

TEST(Cli, DemoRunsAndWritesItsReport) {
  const auto dir = scratch_dir();
  const CliResult r = run_cli("demo --frames 30 --out " + (dir / "demo").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream run_json(dir / "demo/run.json");
  const nlohmann::json j = nlohmann::json::parse(run_json);
  EXPECT_TRUE(j.contains("stages_run"));
  // 30 frames of a clear simulated roadway: SLAM tracks them all within a few cm, the
  // dense cloud lies on the true surfaces and the map claims almost no rock as free.
  EXPECT_EQ(j["slam"]["frames_with_pose"].get<int>(), 30);
  const nlohmann::json& e = j["evaluation"];
  EXPECT_LT(e["ape_se3_m"]["rmse"].get<double>(), 0.05);
  EXPECT_LT(e["dense"]["accuracy_mean_m"].get<double>(), 0.05);
  EXPECT_LT(e["occupancy"]["free_in_solid_fraction"].get<double>(), 0.001);
  EXPECT_EQ(j["feasible"]["false_feasible"].get<int>(), 0);
  for (const char* name : {"map.bt", "map.mmap", "dense.ply", "trajectory.txt", "report.html",
                           "timings.json", "feasible/feasible.png", "recording/rgb.txt"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "demo" / name)) << name;
  }
  EXPECT_NE(r.output.find("report.html"), std::string::npos) << r.output;
}

TEST(Cli, RunRefusesANonEmptyFolderWithoutForce) {
  const auto dir = scratch_dir();
  ASSERT_EQ(
      run_cli("-q sim roadway --length 12 --frames 24 --out " + (dir / "rec").string()).exit_code,
      0);
  std::filesystem::create_directories(dir / "out");
  { std::ofstream(dir / "out" / "keep.txt") << "x\n"; }
  const std::string args =
      "-q run --dataset " + (dir / "rec").string() + " --out " + (dir / "out").string();
  const CliResult refused = run_cli(args);
  EXPECT_EQ(refused.exit_code, 1) << refused.output;
  EXPECT_NE(refused.output.find("--force"), std::string::npos) << refused.output;
  const CliResult forced = run_cli(args + " --force --no-report");
  EXPECT_EQ(forced.exit_code, 0) << forced.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / "keep.txt"));
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / "map.bt"));
  // The trajectory through map integrate gives a map of the same frames (the OctoMap path).
  const CliResult integrated =
      run_cli("map integrate --dataset " + (dir / "rec").string() + " --trajectory " +
              (dir / "out" / "trajectory.txt").string() + " --every 2 --out " +
              (dir / "integrated.bt").string() + " --json");
  ASSERT_EQ(integrated.exit_code, 0) << integrated.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "integrated.bt"));
}

}  // namespace
}  // namespace minemap::test
