// `minemap sim` as a user meets it: every preset, one-line errors, exit codes.

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>

#include "minemap/io/camera_config.hpp"
#include "minemap/io/pcd.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::test {
namespace {

TEST(SimCli, EveryPresetMakesAShortRecording) {
  for (const std::string preset : {"clear", "dusty", "dark", "weak-texture", "loop"}) {
    const auto dir = scratch_dir() / preset;
    const CliResult r = run_cli("-q sim roadway --preset " + preset +
                                " --length 15 --frames 4 --seed 3 --out " + dir.string());
    ASSERT_EQ(r.exit_code, 0) << preset << ": " << r.output;
    EXPECT_EQ(io::TumDataset::open(dir).size(), 4u) << preset;
    const nlohmann::json meta = nlohmann::json::parse(std::ifstream(dir / "metadata.json"));
    EXPECT_EQ(meta["preset"], preset);
  }
}

TEST(SimCli, HandheldUnevenDustyWithOccupancy) {
  const auto dir = scratch_dir();
  const CliResult r = run_cli(
      "-q sim roadway --length 10 --out-and-back --mount handheld --occupancy 0.2 --dust 0.3 "
      "--light uneven --motion-blur 2 --frames 6 --out " +
      dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "occupancy.mmocc"));
  EXPECT_EQ(io::TumDataset::open(dir).size(), 6u);
}

TEST(SimCli, FeasiblePresetListsTheCourseInTheMetadata) {
  const auto dir = scratch_dir();
  const CliResult r = run_cli("-q sim roadway --preset feasible --frames 3 --out " + dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json meta = nlohmann::json::parse(std::ifstream(dir / "metadata.json"));
  EXPECT_EQ(meta["world"]["length_m"], 55.0);
  EXPECT_TRUE(meta["world"]["feasibility_course"].get<bool>());
  ASSERT_EQ(meta["course"]["features"].size(), 8u);
  EXPECT_EQ(meta["course"]["features"][4]["kind"], "rock_pile");
  EXPECT_FALSE(meta["course"]["features"][4]["on_route"].get<bool>());
  const auto other = scratch_dir() / "course";
  ASSERT_EQ(
      run_cli("-q sim roadway --course --length 60 --frames 2 --out " + other.string()).exit_code,
      0);
  const nlohmann::json course = nlohmann::json::parse(std::ifstream(other / "metadata.json"));
  EXPECT_EQ(course["course"]["features"].size(), 8u);
}

void expect_one_line_error(const std::string& args, const std::string& needle) {
  const CliResult r = run_cli(args);
  EXPECT_EQ(r.exit_code, 1) << args << ": " << r.output;
  EXPECT_NE(r.output.find(needle), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
}

TEST(SimCli, BadArgumentsGiveOneLineErrors) {
  const auto dir = scratch_dir();
  const std::string out = " --out " + (dir / "x").string();
  expect_one_line_error("-q sim roadway --length -5" + out, "length -5 m");
  expect_one_line_error("-q sim roadway --dust 1.5" + out, "dust density 1.5");
  expect_one_line_error("-q sim roadway --texture-contrast 2" + out, "texture contrast 2");
  expect_one_line_error("-q sim roadway --speed 0" + out, "speed 0");
  expect_one_line_error("-q sim roadway --readout -0.01" + out, "colour readout -0.01 s");
  expect_one_line_error("-q sim roadway --depth-delay 2" + out, "depth delay 2 s");
  expect_one_line_error("-q sim roadway --course --length 30" + out,
                        "length 30 m below the feasibility course's 54");
  expect_one_line_error("-q sim roadway --preset loop --course" + out,
                        "the feasibility course needs the roadway layout");
  std::ofstream(dir / "keep.txt") << "x";
  expect_one_line_error("-q sim roadway --length 10 --out " + dir.string(),
                        "not empty (use --force)");
  EXPECT_EQ(
      run_cli("-q sim roadway --length 10 --frames 2 --force --out " + dir.string()).exit_code, 0);
  EXPECT_EQ(run_cli("sim roadway --light purple" + out).exit_code, 2);
  EXPECT_EQ(run_cli("sim roadway").exit_code, 2);
}

TEST(SimCli, RollingShutterAndDepthDelaySayItInCameraYaml) {
  const auto dir = scratch_dir();
  const CliResult r = run_cli(
      "-q sim roadway --length 12 --frames 2 --readout 0.024 "
      "--depth-delay 0.01 --out " +
      dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const io::RigConfig rig = io::read_rig_config(dir / "camera.yaml");
  EXPECT_DOUBLE_EQ(rig.color_readout_s, 0.024);
  EXPECT_FALSE(rig.depth_synchronized);
  EXPECT_EQ(io::TumDataset::open(dir).size(), 2u);
}

TEST(SimCli, ScanModeWritesATumRecording) {
  MINEMAP_REQUIRE_DATA(data, "jinchuan_mine_lidar_pcd/dataset/2025-04-21-11-04-46.pcd");
  const auto dir = scratch_dir();
  const CliResult r =
      run_cli("-q sim scan --cloud " + data.string() + " --frames 4 --out " + dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const io::TumDataset dataset = io::TumDataset::open(dir);
  ASSERT_EQ(dataset.size(), 4u);
  const io::RgbdFrame frame = dataset.load(3);
  EXPECT_EQ(frame.depth_m.cols, 640);
  EXPECT_GT(cv::countNonZero(frame.depth_m), 640 * 480 / 2);
  EXPECT_TRUE(std::filesystem::exists(dir / "groundtruth.txt"));
  EXPECT_TRUE(std::filesystem::exists(dir / "camera.yaml"));
  const nlohmann::json meta = nlohmann::json::parse(std::ifstream(dir / "metadata.json"));
  EXPECT_EQ(meta["preset"], "scan");
  EXPECT_GT(meta["world"]["min_clearance_m"].get<double>(), 0.5);
}

TEST(SimCli, ScanModeBadInputGivesOneLineErrors) {
  const auto dir = scratch_dir();
  const std::string out = " --out " + (dir / "x").string();
  expect_one_line_error("-q sim scan --cloud " + (dir / "missing.pcd").string() + out,
                        "missing.pcd: no such point cloud file");
  PointCloud tiny;
  for (int i = 0; i < 50; ++i) tiny.points.emplace_back(0.1f * static_cast<float>(i), 0.0f, 0.0f);
  io::write_pcd(dir / "tiny.pcd", tiny);
  expect_one_line_error("-q sim scan --cloud " + (dir / "tiny.pcd").string() + out,
                        "tiny.pcd: 50 points");
  PointCloud floor;  // enough points, but no drift around the camera
  for (int i = 0; i < 3600; ++i) {
    floor.points.emplace_back(0.1f * static_cast<float>(i % 60), 0.1f * static_cast<float>(i / 60),
                              0.0f);
  }
  io::write_pcd(dir / "floor.pcd", floor);
  expect_one_line_error("-q sim scan --cloud " + (dir / "floor.pcd").string() + out, "floor.pcd: ");
  expect_one_line_error("-q sim scan --speed 0 --cloud " + (dir / "tiny.pcd").string() + out,
                        "speed 0");
  expect_one_line_error("-q sim scan --dust 1.5 --cloud " + (dir / "tiny.pcd").string() + out,
                        "dust density 1.5 outside [0, 1]");
  EXPECT_EQ(run_cli("sim scan --out " + (dir / "y").string()).exit_code, 2);
}

}  // namespace
}  // namespace minemap::test
