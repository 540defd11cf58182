// `minemap depth` as a user meets it: stereo recordings to TUM folders, filter chains, errors.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "minemap/io/camera_config.hpp"
#include "minemap/io/image_io.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::test {
namespace {

namespace fs = std::filesystem;

TEST(DepthCli, StereoRecordingToTumFolderThenFilter) {
  MINEMAP_REQUIRE_DATA(data, "mrpt_stereo_calib_pairs");
  const fs::path dir = scratch_dir();
  ASSERT_EQ(run_cli("calib stereo --images " + data.string() +
                    " --board chessboard:9x6:0.025 --fix-k3 --out " + (dir / "rig.yaml").string())
                .exit_code,
            0);
  fs::create_directories(dir / "left");
  fs::create_directories(dir / "right");
  for (int i = 0; i < 4; ++i) {
    fs::copy_file(data / (std::to_string(i) + "_left.jpg"),
                  dir / "left" / (std::to_string(i) + ".jpg"));
    fs::copy_file(data / (std::to_string(i) + "_right.jpg"),
                  dir / "right" / (std::to_string(i) + ".jpg"));
  }
  const CliResult r =
      run_cli("depth stereo --left " + (dir / "left").string() + " --right " +
              (dir / "right").string() + " --rig " + (dir / "rig.yaml").string() + " --out " +
              (dir / "tum").string() + " --num-disparities 128 --filters range,median");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const io::RigConfig depth_rig = io::read_rig_config(dir / "tum" / "rig.yaml");
  EXPECT_TRUE(depth_rig.depth_camera.distortion.is_zero());  // rectified
  const io::TumDataset tum = io::TumDataset::open(dir / "tum", {0.02, depth_rig.depth_scale});
  ASSERT_EQ(tum.size(), 4u);
  const io::RgbdFrame frame = tum.load(0);
  EXPECT_GT(cv::countNonZero(frame.depth_m), static_cast<int>(frame.depth_m.total() / 10));

  const CliResult f =
      run_cli("depth filter --dataset " + (dir / "tum").string() + " --out " +
              (dir / "filtered").string() + " --camera " + (dir / "tum" / "rig.yaml").string());
  ASSERT_EQ(f.exit_code, 0) << f.output;
  const io::TumDataset filtered =
      io::TumDataset::open(dir / "filtered", {0.02, depth_rig.depth_scale});
  ASSERT_EQ(filtered.size(), 4u);
  EXPECT_GE(cv::countNonZero(filtered.load(3).depth_m), cv::countNonZero(tum.load(3).depth_m));
  EXPECT_TRUE(fs::exists(dir / "filtered" / "rig.yaml"));
}

TEST(DepthCli, BadInputGivesOneLineErrors) {
  const fs::path dir = scratch_dir();
  fs::create_directories(dir / "left");
  fs::create_directories(dir / "right");
  cv::imwrite((dir / "left" / "0.png").string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(1)));
  io::RigConfig mono = io::tum_freiburg1_rig();
  io::write_rig_config(dir / "mono.yaml", mono);
  const std::string pair =
      " --left " + (dir / "left").string() + " --right " + (dir / "right").string();
  const CliResult no_stereo =
      run_cli("depth stereo" + pair + " --rig " + (dir / "mono.yaml").string() + " --out " +
              (dir / "o").string());
  EXPECT_EQ(no_stereo.exit_code, 1);
  EXPECT_NE(no_stereo.output.find("mono.yaml: key 'stereo' is missing"), std::string::npos)
      << no_stereo.output;
  mono.stereo = io::StereoPair{mono.depth_camera, mono.depth_camera,
                               Rigid3d(Eigen::Quaterniond::Identity(), {-0.05, 0.0, 0.0})};
  io::write_rig_config(dir / "stereo.yaml", mono);
  const CliResult empty =
      run_cli("depth stereo" + pair + " --rig " + (dir / "stereo.yaml").string() + " --out " +
              (dir / "o").string());
  EXPECT_EQ(empty.exit_code, 1);
  EXPECT_NE(empty.output.find("right: no images"), std::string::npos) << empty.output;
  cv::imwrite((dir / "right" / "0.png").string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(1)));
  const CliResult size = run_cli("depth stereo" + pair + " --rig " +
                                 (dir / "stereo.yaml").string() + " --out " + (dir / "o").string());
  EXPECT_EQ(size.exit_code, 1);
  EXPECT_NE(size.output.find("the calibration is for 640x480"), std::string::npos) << size.output;
  const CliResult no_list =
      run_cli("depth filter --dataset " + dir.string() + " --out " + (dir / "f").string());
  EXPECT_EQ(no_list.exit_code, 1);
  EXPECT_NE(no_list.output.find("depth.txt"), std::string::npos) << no_list.output;
  std::ofstream(dir / "depth.txt") << "0.0 depth/0.png\n";
  fs::create_directories(dir / "depth");
  cv::imwrite((dir / "depth" / "0.png").string(), cv::Mat(48, 64, CV_16UC1, cv::Scalar(5000)));
  const CliResult chain = run_cli("depth filter --dataset " + dir.string() + " --out " +
                                  (dir / "f").string() + " --filters median,blur");
  EXPECT_EQ(chain.exit_code, 1);
  EXPECT_NE(chain.output.find("unknown stage 'blur'"), std::string::npos) << chain.output;
  const CliResult kernel = run_cli("depth filter --dataset " + dir.string() + " --out " +
                                   (dir / "f").string() + " --filters median --median 7");
  EXPECT_EQ(kernel.exit_code, 1);
  EXPECT_NE(kernel.output.find("kernel 7 must be 3 or 5"), std::string::npos) << kernel.output;
  const CliResult same =
      run_cli("depth filter --dataset " + dir.string() + " --out " + dir.string());
  EXPECT_EQ(same.exit_code, 1);
  EXPECT_NE(same.output.find("--out must differ from --dataset"), std::string::npos) << same.output;
}

}  // namespace
}  // namespace minemap::test
