// `minemap depth` as a user meets it: stereo recordings to TUM folders, filter chains, errors.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "minemap/io/camera_config.hpp"
#include "minemap/io/image_io.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::test {
namespace {

namespace fs = std::filesystem;

// A rectified stereo pair of ideal cameras (fx 500 px, baseline 5 cm) seeing random texture:
// the top half at 10 px disparity (2.5 m), the bottom half at 40 px (0.625 m). Writes the rig
// as stereo.yaml with `depth_scale` and the images under left/ and right/ with the given names.
void write_synthetic_stereo(const fs::path& dir, const std::vector<std::string>& names,
                            double depth_scale) {
  PinholeCamera camera;
  camera.width = 320;
  camera.height = 240;
  camera.fx = camera.fy = 500.0;
  camera.cx = 160.0;
  camera.cy = 120.0;
  io::RigConfig rig;
  rig.depth_camera = camera;
  rig.depth_scale = depth_scale;
  rig.stereo =
      io::StereoPair{camera, camera, Rigid3d(Eigen::Quaterniond::Identity(), {-0.05, 0.0, 0.0})};
  io::write_rig_config(dir / "stereo.yaml", rig);
  fs::create_directories(dir / "left");
  fs::create_directories(dir / "right");
  cv::Mat texture(camera.height, camera.width + 64, CV_8UC1);
  cv::RNG rng(7);
  rng.fill(texture, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(texture, texture, cv::Size(3, 3), 0.8);
  const cv::Mat left = texture(cv::Rect(0, 0, camera.width, camera.height)).clone();
  cv::Mat right(left.size(), CV_8UC1);
  const int half = camera.height / 2;
  texture(cv::Rect(10, 0, camera.width, half)).copyTo(right(cv::Rect(0, 0, camera.width, half)));
  texture(cv::Rect(40, half, camera.width, half))
      .copyTo(right(cv::Rect(0, half, camera.width, half)));
  for (const std::string& name : names) {
    cv::imwrite((dir / "left" / name).string(), left);
    cv::imwrite((dir / "right" / name).string(), right);
  }
}

std::string stereo_args(const fs::path& dir, const std::string& out) {
  return "-q depth stereo --left " + (dir / "left").string() + " --right " +
         (dir / "right").string() + " --rig " + (dir / "stereo.yaml").string() + " --out " +
         (dir / out).string();
}

std::vector<double> list_times(const fs::path& list) {
  std::vector<double> times;
  for (const io::TumListEntry& e : io::read_tum_list(list)) times.push_back(e.timestamp_s);
  return times;
}

TEST(DepthCli, StereoDepthBeyondThePngRangeIsWrittenAsNoReading) {
  const fs::path dir = scratch_dir();
  // 5000 units per metre stores up to 13.1 m: every depth of the scene is stored.
  write_synthetic_stereo(dir, {"000000.png"}, 5000.0);
  const CliResult in_range = run_cli(stereo_args(dir, "tum5000"));
  ASSERT_EQ(in_range.exit_code, 0) << in_range.output;
  // 50000 units per metre stores up to 65535 / 50000 = 1.31 m: the same stereo depth beyond
  // that must be "no reading", never 65535 (a wall at 1.31 m); nearer depth is unchanged.
  write_synthetic_stereo(dir, {"000000.png"}, 50000.0);
  const CliResult beyond = run_cli(stereo_args(dir, "tum50000"));
  ASSERT_EQ(beyond.exit_code, 0) << beyond.output;
  const cv::Mat a = cv::imread((dir / "tum5000/depth/0.000000.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat b =
      cv::imread((dir / "tum50000/depth/0.000000.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(a.type(), CV_16UC1);
  ASSERT_EQ(b.type(), CV_16UC1);
  const double limit_m = 65535.0 / 50000.0;
  int far = 0, near = 0;
  for (int v = 0; v < a.rows; ++v) {
    for (int u = 0; u < a.cols; ++u) {
      const double depth_m = a.at<std::uint16_t>(v, u) / 5000.0;
      const double written_m = b.at<std::uint16_t>(v, u) / 50000.0;
      if (depth_m > limit_m + 1e-3) {
        ++far;
        EXPECT_EQ(b.at<std::uint16_t>(v, u), 0)
            << "far depth " << depth_m << " m at " << u << "," << v;
      } else if (depth_m > 0.0 && depth_m < limit_m - 1e-3) {
        ++near;
        EXPECT_NEAR(written_m, depth_m, 2e-4);
      }
      if (HasFailure()) return;
    }
  }
  EXPECT_GT(far, 320 * 120 / 3);  // most of the 2.5 m half was matched
  EXPECT_GT(near, 320 * 120 / 3);
}

TEST(DepthCli, NumberedImagesAreTimedByFpsAndTimeStampNamesByName) {
  const fs::path dir = scratch_dir();
  write_synthetic_stereo(dir, {"000000.png", "000001.png", "000007.png"}, 5000.0);
  const CliResult numbered = run_cli(stereo_args(dir, "numbered") + " --fps 30");
  ASSERT_EQ(numbered.exit_code, 0) << numbered.output;
  const std::vector<double> t = list_times(dir / "numbered" / "rgb.txt");
  ASSERT_EQ(t.size(), 3u);
  EXPECT_NEAR(t[0], 0.0, 1e-6);
  EXPECT_NEAR(t[1], 1.0 / 30.0, 1e-6);  // not 1 s
  EXPECT_NEAR(t[2], 2.0 / 30.0, 1e-6);  // the third image, not 7 s
  EXPECT_EQ(list_times(dir / "numbered" / "depth.txt"), t);

  const fs::path stamped = dir / "stamped";
  fs::create_directories(stamped);
  write_synthetic_stereo(stamped, {"9.5.png", "10.25.png"}, 5000.0);  // time order, not name
  const CliResult by_name = run_cli(stereo_args(stamped, "out"));
  ASSERT_EQ(by_name.exit_code, 0) << by_name.output;
  EXPECT_EQ(list_times(stamped / "out" / "rgb.txt"), (std::vector<double>{9.5, 10.25}));

  std::ofstream(dir / "times.txt") << "# t\n100.0\n100.5\n101.0 extra\n";
  const CliResult listed =
      run_cli(stereo_args(dir, "listed") + " --times " + (dir / "times.txt").string());
  ASSERT_EQ(listed.exit_code, 0) << listed.output;
  EXPECT_EQ(list_times(dir / "listed" / "rgb.txt"), (std::vector<double>{100.0, 100.5, 101.0}));
  std::ofstream(dir / "short.txt") << "100.0\n";
  const CliResult short_list =
      run_cli(stereo_args(dir, "short") + " --times " + (dir / "short.txt").string());
  EXPECT_EQ(short_list.exit_code, 1);
  EXPECT_NE(short_list.output.find("short.txt: 1 time stamps, but"), std::string::npos)
      << short_list.output;
}

// A 64x48 depth map in a TUM folder: a wall at 1.5 m and a 20x20 px box at 2.5 m, whose
// corners a 3x3 and a 5x5 median round off differently (the box is larger than a speckle).
void write_depth_folder(const fs::path& dir) {
  fs::create_directories(dir / "depth");
  cv::Mat raw(48, 64, CV_16UC1, cv::Scalar(7500));
  raw(cv::Rect(20, 14, 20, 20)).setTo(12500);
  cv::imwrite((dir / "depth" / "0.png").string(), raw);
  std::ofstream(dir / "depth.txt") << "0.0 depth/0.png\n";
}

cv::Mat filtered_depth(const fs::path& dir, const std::string& out, const std::string& flags) {
  const CliResult r = run_cli("-q depth filter --dataset " + dir.string() + " --out " +
                              (dir / out).string() + " " + flags);
  EXPECT_EQ(r.exit_code, 0) << flags << ": " << r.output;
  return cv::imread((dir / out / "depth" / "0.png").string(), cv::IMREAD_UNCHANGED);
}

bool same_image(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

TEST(DepthCli, StageFlagsTakeEffectInTheDefaultChainOrAreRefused) {
  const fs::path dir = scratch_dir();
  write_depth_folder(dir / "in");
  const fs::path in = dir / "in";
  const cv::Mat plain = filtered_depth(in, "plain", "--filters default");
  const cv::Mat median3 = filtered_depth(in, "median3", "--filters default --median 3");
  const cv::Mat spelled =
      filtered_depth(in, "spelled", "--filters range,median,speckle,temporal,spatial --median 3");
  ASSERT_FALSE(plain.empty());
  ASSERT_FALSE(median3.empty());
  EXPECT_FALSE(same_image(plain, median3)) << "--median 3 was dropped from --filters default";
  EXPECT_TRUE(same_image(median3, spelled));
  const cv::Mat near = filtered_depth(in, "near", "--max-depth 2");  // "default" by default
  EXPECT_FALSE(same_image(plain, near));

  // A flag whose stage is not in the chain is a usage error, and nothing is written.
  const CliResult unused = run_cli("depth filter --dataset " + in.string() + " --out " +
                                   (dir / "unused").string() + " --filters temporal --median 3");
  EXPECT_EQ(unused.exit_code, 2);
  EXPECT_NE(unused.output.find("--median"), std::string::npos) << unused.output;
  EXPECT_NE(unused.output.find("'median' is not in --filters 'temporal'"), std::string::npos)
      << unused.output;
  EXPECT_FALSE(fs::exists(dir / "unused"));
  write_synthetic_stereo(dir, {"000000.png"}, 5000.0);
  const CliResult stereo = run_cli(stereo_args(dir, "stereo") + " --speckle-size 50");
  EXPECT_EQ(stereo.exit_code, 2) << stereo.output;  // depth stereo has no stage by default
  EXPECT_FALSE(fs::exists(dir / "stereo"));
}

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
  const io::RigConfig depth_rig = io::read_rig_config(dir / "tum" / "camera.yaml");
  EXPECT_TRUE(depth_rig.depth_camera.distortion.is_zero());  // rectified
  const io::TumDataset tum = io::TumDataset::open(dir / "tum", {0.02, depth_rig.depth_scale});
  ASSERT_EQ(tum.size(), 4u);
  const io::RgbdFrame frame = tum.load(0);
  EXPECT_GT(cv::countNonZero(frame.depth_m), static_cast<int>(frame.depth_m.total() / 10));

  const CliResult f =
      run_cli("depth filter --dataset " + (dir / "tum").string() + " --out " +
              (dir / "filtered").string() + " --camera " + (dir / "tum" / "camera.yaml").string());
  ASSERT_EQ(f.exit_code, 0) << f.output;
  const io::TumDataset filtered =
      io::TumDataset::open(dir / "filtered", {0.02, depth_rig.depth_scale});
  ASSERT_EQ(filtered.size(), 4u);
  EXPECT_GE(cv::countNonZero(filtered.load(3).depth_m), cv::countNonZero(tum.load(3).depth_m));
  EXPECT_TRUE(fs::exists(dir / "filtered" / "camera.yaml"));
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
  EXPECT_EQ(chain.exit_code, 2);  // a bad flag value is a usage error
  EXPECT_NE(chain.output.find("unknown stage 'blur'"), std::string::npos) << chain.output;
  const CliResult kernel = run_cli("depth filter --dataset " + dir.string() + " --out " +
                                   (dir / "f").string() + " --filters median --median 7");
  EXPECT_EQ(kernel.exit_code, 2);
  EXPECT_NE(kernel.output.find("--median"), std::string::npos) << kernel.output;
  const CliResult same =
      run_cli("depth filter --dataset " + dir.string() + " --out " + dir.string());
  EXPECT_EQ(same.exit_code, 1);
  EXPECT_NE(same.output.find("--out must differ from --dataset"), std::string::npos) << same.output;
}

}  // namespace
}  // namespace minemap::test
