// The camera of a recording as a user meets it: never a silent default (issue 15).

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "minemap/io/camera_config.hpp"
#include "minemap/io/ply.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::test {
namespace {

namespace fs = std::filesystem;

// A TUM folder of `frames` frames of `size`, depth 1 m everywhere (or 0), identity poses.
void write_recording(const fs::path& dir, cv::Size size, int frames, bool with_depth) {
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  std::ofstream rgb(dir / "rgb.txt"), depth(dir / "depth.txt"), gt(dir / "groundtruth.txt");
  for (int i = 0; i < frames; ++i) {
    const std::string t = std::to_string(1.0 + i / 30.0);
    cv::imwrite((dir / "rgb" / (std::to_string(i) + ".png")).string(),
                cv::Mat(size, CV_8UC3, cv::Scalar(40, 80, 120)));
    cv::imwrite((dir / "depth" / (std::to_string(i) + ".png")).string(),
                cv::Mat(size, CV_16UC1, cv::Scalar(with_depth ? 5000 : 0)));
    rgb << t << " rgb/" << i << ".png\n";
    depth << t << " depth/" << i << ".png\n";
    gt << t << " 0 0 0 0 0 0 1\n";
  }
}

PinholeCamera small_camera() {
  PinholeCamera c;
  c.width = 64;
  c.height = 48;
  c.fx = c.fy = 50.0;
  c.cx = 31.5;
  c.cy = 23.5;
  return c;
}

TEST(CameraChoice, WithoutCameraYamlOrCameraFlagSlamAndFuseRefuseToGuess) {
  const fs::path dir = scratch_dir();
  write_recording(dir / "rec", {640, 480}, 2, true);
  const std::string rec = (dir / "rec").string();
  for (const std::string& command :
       {"slam --dataset " + rec + " --out " + (dir / "slam").string(),
        "cloud fuse --dataset " + rec + " --out " + (dir / "cloud.ply").string()}) {
    const CliResult r = run_cli(command);
    EXPECT_EQ(r.exit_code, 2) << command << "\n" << r.output;
    EXPECT_NE(r.output.find("--camera"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("camera.yaml"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("tum-fr1"), std::string::npos) << r.output;
  }
  EXPECT_FALSE(fs::exists(dir / "slam"));
  EXPECT_FALSE(fs::exists(dir / "cloud.ply"));
  const CliResult named = run_cli("-q cloud fuse --dataset " + rec + " --camera tum-fr1 --out " +
                                  (dir / "cloud.ply").string());
  EXPECT_EQ(named.exit_code, 0) << named.output;
  const CliResult unknown = run_cli("-q cloud fuse --dataset " + rec + " --camera tum-fr9 --out " +
                                    (dir / "other.ply").string());
  EXPECT_EQ(unknown.exit_code, 1) << unknown.output;
  EXPECT_NE(unknown.output.find("tum-fr9"), std::string::npos) << unknown.output;
}

TEST(CameraChoice, CloudFuseUsesTheRecordingsOwnCamera) {
  const fs::path dir = scratch_dir();
  write_recording(dir / "rec", {64, 48}, 1, true);
  io::RigConfig rig;
  rig.depth_camera = small_camera();
  io::write_rig_config(dir / "rec" / "camera.yaml", rig);
  const CliResult r = run_cli("-q cloud fuse --dataset " + (dir / "rec").string() + " --out " +
                              (dir / "cloud.ply").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const PointCloud cloud = io::read_ply(dir / "cloud.ply");
  ASSERT_EQ(cloud.size(), 64u * 48u);
  float max_x = 0.0f;
  for (const Eigen::Vector3f& p : cloud.points) max_x = std::max(max_x, p.x());
  EXPECT_NEAR(max_x, (63 - 31.5) / 50.0, 1e-4);  // the pinhole of camera.yaml, 1 m away
}

double stereo_weight_of(const std::string& args, const fs::path& out) {
  const CliResult r = run_cli("-q slam " + args + " --out " + out.string());
  EXPECT_EQ(r.exit_code, 1) << r.output;  // black frames start no map, but the report is written
  std::ifstream report(out / "tracking.json");
  return nlohmann::json::parse(report)["summary"]["camera"]["stereo_weight"].get<double>();
}

TEST(CameraChoice, StereoWeightComesFromTheCameraNotFromTheFlag) {
  const fs::path dir = scratch_dir();
  write_recording(dir / "rec", {640, 480}, 2, false);
  const std::string rec = " --dataset " + (dir / "rec").string();
  io::write_rig_config(dir / "fr1.yaml", io::tum_freiburg1_rig());
  EXPECT_DOUBLE_EQ(stereo_weight_of(rec + " --camera tum-fr1", dir / "a"), 0.1);
  // The same Kinect from a file: its depth is still not synchronized with its colour.
  EXPECT_DOUBLE_EQ(stereo_weight_of(rec + " --camera " + (dir / "fr1.yaml").string(), dir / "b"),
                   0.1);
  io::RigConfig synchronized = io::tum_freiburg1_rig();
  synchronized.depth_synchronized = true;
  io::write_rig_config(dir / "rec" / "camera.yaml", synchronized);
  EXPECT_DOUBLE_EQ(stereo_weight_of(rec, dir / "c"), 1.0);
  EXPECT_DOUBLE_EQ(stereo_weight_of(rec + " --stereo-weight 0.5", dir / "d"), 0.5);
}

}  // namespace
}  // namespace minemap::test
