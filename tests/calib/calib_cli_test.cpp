// `minemap calib` as a user meets it: outputs, JSON, verdicts and one-line errors.

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "board_renderer.hpp"
#include "minemap/io/camera_config.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::test {
namespace {

namespace fs = std::filesystem;

// The JSON object printed on stdout (log lines go to stderr, captured after it).
nlohmann::json json_of(const std::string& output) {
  const std::size_t begin = output.find("{\n");
  const std::size_t end = output.rfind("\n}");
  return nlohmann::json::parse(output.substr(begin, end + 2 - begin));
}

TEST(CalibCli, BoardWritesPngAndMillimetreSvg) {
  const fs::path dir = scratch_dir();
  const CliResult r =
      run_cli("calib board --board charuco:5x7:0.03:0.015:DICT_4X4_50 --px-per-mm 5 --out " +
              (dir / "board.png").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const cv::Mat png = cv::imread((dir / "board.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(png.cols, (150 + 20) * 5);
  EXPECT_EQ(png.rows, (210 + 20) * 5);
  EXPECT_TRUE(fs::exists(dir / "board.svg"));
}

TEST(CalibCli, BadInputGivesOneLineErrors) {
  const fs::path dir = scratch_dir();
  const CliResult spec =
      run_cli("calib board --board charuco:5x7:0.04 --out " + (dir / "b.png").string());
  EXPECT_EQ(spec.exit_code, 1);
  EXPECT_NE(spec.output.find("board spec 'charuco:5x7:0.04'"), std::string::npos) << spec.output;
  const CliResult missing =
      run_cli("calib mono --images " + (dir / "nowhere").string() + " --out x.yaml");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.output.find("nowhere: image folder not found"), std::string::npos)
      << missing.output;
  cv::imwrite((dir / "blank.png").string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
  const CliResult blank =
      run_cli("calib mono --images " + dir.string() + " --out " + (dir / "x.yaml").string());
  EXPECT_EQ(blank.exit_code, 1);
  EXPECT_NE(blank.output.find("found in 0 of 1 images"), std::string::npos) << blank.output;
  const CliResult pairs =
      run_cli("calib stereo --images " + dir.string() + " --out " + (dir / "x.yaml").string());
  EXPECT_EQ(pairs.exit_code, 1);
  EXPECT_NE(pairs.output.find("no image sets named with 'left' 'right' found"), std::string::npos)
      << pairs.output;
  EXPECT_EQ(run_cli("calib mono --out x.yaml").exit_code, 2);
}

TEST(CalibCli, ThresholdFailureIsAVerdictWithExitCode) {
  MINEMAP_REQUIRE_DATA(data, "opencv_charuco_tutorial_photos");
  const fs::path dir = scratch_dir();
  const CliResult r = run_cli("calib mono --images " + (data / "images").string() +
                              " --threshold 0.05 --out " + (dir / "rig.yaml").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("calibration rejected: camera camera RMS"), std::string::npos)
      << r.output;
  EXPECT_TRUE(fs::exists(dir / "rig.report.json"));
  EXPECT_TRUE(fs::exists(dir / "rig.camera.residuals.png"));
  EXPECT_FALSE(fs::exists(dir / "rig.yaml"));  // a rejected calibration is not written as a rig
}

TEST(CalibCli, StereoChessboardPairsToRigAndJson) {
  MINEMAP_REQUIRE_DATA(data, "mrpt_stereo_calib_pairs");
  const fs::path dir = scratch_dir();
  const CliResult r =
      run_cli("calib stereo --images " + data.string() +
              " --board chessboard:9x6:0.025 --fix-k3 --json --out " + (dir / "rig.yaml").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = json_of(r.output);
  ASSERT_EQ(j["cameras"].size(), 2u);
  for (const auto& c : j["cameras"]) {
    for (const char* key : {"fx", "fy", "cx", "cy", "rms_px"}) EXPECT_TRUE(c.contains(key)) << key;
    EXPECT_LT(c["rms_px"].get<double>(), 1.111);
  }
  EXPECT_TRUE(j["passed"].get<bool>());
  const io::RigConfig rig = io::read_rig_config(dir / "rig.yaml");
  ASSERT_TRUE(rig.stereo.has_value());
  EXPECT_NEAR(rig.stereo->right_from_left.translation().norm(),
              j["right_from_left"]["baseline_m"].get<double>(), 1e-9);
  cv::FileStorage opencv((dir / "rig.opencv.yml").string(), cv::FileStorage::READ);
  cv::Mat q;
  opencv["Q"] >> q;
  EXPECT_EQ(q.size(), cv::Size(4, 4));
  EXPECT_TRUE(fs::exists(dir / "rig.left.residuals.png"));
  EXPECT_TRUE(fs::exists(dir / "rig.right.residuals.png"));
}

TEST(CalibCli, RgbdFolderOfRenderedViewsToRigWithRgbCamera) {
  const fs::path dir = scratch_dir();
  const calib::Board board(calib::parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250"));
  PinholeCamera stereo_camera;
  stereo_camera.width = 640;
  stereo_camera.height = 400;
  stereo_camera.fx = stereo_camera.fy = 450.0;
  stereo_camera.cx = 320.0;
  stereo_camera.cy = 200.0;
  PinholeCamera rgb = stereo_camera;
  rgb.width = 800;
  rgb.height = 600;
  rgb.fx = rgb.fy = 600.0;
  rgb.cx = 400.0;
  rgb.cy = 300.0;
  const Rigid3d right_from_left(Eigen::Quaterniond::Identity(), {-0.075, 0.0, 0.0});
  const Rigid3d rgb_from_left(Eigen::Quaterniond::Identity(), {-0.0375, 0.0, 0.0});
  const BoardRenderer left_renderer(board, stereo_camera), rgb_renderer(board, rgb);
  const std::vector<std::array<double, 5>> poses = {
      {0.0, 0.45, 0.0, 0.0, 0.0}, {0.0, 0.45, 0.5, 0.0, 0.1},   {0.0, 0.45, -0.5, 0.0, -0.1},
      {0.0, 0.45, 0.0, 0.5, 0.2}, {0.0, 0.45, 0.0, -0.5, -0.2}, {0.05, 0.5, 0.3, 0.3, 0.3}};
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const auto& p = poses[i];
    const Rigid3d left_from_board = board_pose(board, {0.0375 + p[0], 0.0, p[1]}, p[2], p[3], p[4]);
    const std::string n = std::to_string(i);
    cv::imwrite((dir / (n + "_left.png")).string(), left_renderer.render(left_from_board));
    cv::imwrite((dir / (n + "_right.png")).string(),
                left_renderer.render(right_from_left * left_from_board));
    cv::imwrite((dir / (n + "_rgb.png")).string(),
                rgb_renderer.render(rgb_from_left * left_from_board));
  }
  const CliResult r =
      run_cli("calib rgbd --images " + dir.string() +
              " --subpixel-window 3 --fix-k3 --json --out " + (dir / "rig.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = json_of(r.output);
  ASSERT_EQ(j["cameras"].size(), 3u);
  EXPECT_EQ(j["cameras"][2]["label"], "rgb");
  EXPECT_NEAR(j["rgb_from_left"]["baseline_m"].get<double>(), 0.0375, 0.002);
  const io::RigConfig rig = io::read_rig_config(dir / "rig.json");
  ASSERT_TRUE(rig.rgb_camera.has_value());
  ASSERT_TRUE(rig.stereo.has_value());
  EXPECT_EQ(rig.rgb_camera->width, 800);
  EXPECT_NEAR(rig.rgb_camera->fx, 600.0, 3.0);
  EXPECT_NEAR(rig.stereo->right_from_left.translation().norm(), 0.075, 0.002);
}

}  // namespace
}  // namespace minemap::test
