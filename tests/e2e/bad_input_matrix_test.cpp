// The bad-input matrix of issue 15: one table of broken inputs across the commands. Each case
// asserts the exit code, a one-line message naming the file, line or value at fault, that no
// output was left behind and that a previous output is intact.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "minemap/io/camera_config.hpp"
#include "minemap/io/pcd.hpp"
#include "minemap/io/ply.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::test {
namespace {

namespace fs = std::filesystem;

void write(const fs::path& p, const std::string& bytes) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << bytes;
}

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string ply_header(int vertices, bool binary = false) {
  return std::string("ply\nformat ") + (binary ? "binary_little_endian" : "ascii") +
         " 1.0\nelement vertex " + std::to_string(vertices) +
         "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
}

std::string binary_floats(const std::vector<float>& values) {
  std::string bytes(values.size() * sizeof(float), '\0');
  std::memcpy(bytes.data(), values.data(), bytes.size());
  return bytes;
}

std::string png_bytes(const cv::Mat& image) {
  std::vector<unsigned char> bytes;
  cv::imencode(".png", image, bytes);
  return {bytes.begin(), bytes.end()};
}

// A TUM recording of two 640x480 frames with identity poses; `damage` breaks one thing.
void write_recording(const fs::path& dir, const std::string& damage) {
  const cv::Size size = damage == "size" ? cv::Size(64, 48) : cv::Size(640, 480);
  std::string rgb, depth, gt;
  for (int i = 0; i < 2; ++i) {
    const std::string t = std::to_string(1.0 + i / 30.0);
    write(dir / "rgb" / (std::to_string(i) + ".png"),
          png_bytes(cv::Mat(size, CV_8UC3, cv::Scalar(30, 60, 90))));
    const cv::Mat d = damage == "8bit" ? cv::Mat(size, CV_8UC1, cv::Scalar(9))
                                       : cv::Mat(size, CV_16UC1, cv::Scalar(5000));
    write(dir / "depth" / (std::to_string(i) + ".png"), png_bytes(d));
    rgb += t + " rgb/" + std::to_string(i) + ".png\n";
    depth += (damage == "non-monotonic" ? std::to_string(2.0 - i) : t) + " depth/" +
             std::to_string(i) + ".png\n";
    gt += t + " 0 0 0 0 0 0 1\n";
  }
  if (damage == "truncated-png") {
    const std::string png = read(dir / "rgb" / "1.png");
    write(dir / "rgb" / "1.png", png.substr(0, png.size() / 3));
  }
  if (damage == "missing-image") fs::remove(dir / "rgb" / "1.png");
  if (damage == "second-8bit") {
    write(dir / "depth" / "1.png", png_bytes(cv::Mat(size, CV_8UC1, cv::Scalar(9))));
  }
  if (damage == "three-fields") depth = "1.0 depth/0.png extra\n";
  write(dir / "rgb.txt", rgb);
  write(dir / "depth.txt", depth);
  write(dir / "groundtruth.txt", gt);
  if (damage == "camera-key") {
    write(dir / "camera.yaml",
          "%YAML:1.0\ndepth_camera:\n  width: 640\n  height: 480\n  fy: 5\n  cx: 1\n  cy: 1\n");
  }
  if (damage == "camera-binary") write(dir / "camera.yaml", png_bytes(cv::Mat(8, 8, CV_8UC1)));
}

struct BadInput {
  std::string args;  // "{d}" is the scratch folder
  int exit_code;
  std::string needle;                    // in the message: the file, line or value at fault
  std::vector<std::string> absent = {};  // outputs that must not exist afterwards
  std::vector<std::string> intact = {};  // previous outputs that must keep their content
  bool one_line = true;
};

std::string expand(std::string text, const std::string& dir) {
  for (std::size_t at; (at = text.find("{d}")) != std::string::npos;) text.replace(at, 3, dir);
  return text;
}

class BadInputMatrix : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = scratch_dir();
    const fs::path d = dir_;
    const std::string pose = " 0 0 0 0 0 0 1\n";
    write(d / "gt.txt", "1" + pose + "2" + pose + "3" + pose);
    write(d / "empty.txt", "");
    write(d / "truncated.txt", "1" + pose + "2 0 0 0 0 0\n");
    write(d / "non_monotonic.txt", "1" + pose + "3" + pose + "2" + pose);
    write(d / "nan.txt", "1" + pose + "2 0 nan 0 0 0 0 1\n");
    write(d / "huge.txt", "1" + pose + "2 1e300 0 0 0 0 0 1\n");
    write(d / "bad_quaternion.txt", "1" + pose + "2 0 0 0 0 0 0 0\n");
    write(d / "image.txt", png_bytes(cv::Mat(8, 8, CV_8UC1, cv::Scalar(3))));
    fs::create_directories(d / "folder.txt");
    write(d / "ok.ply", ply_header(2) + "1 2 3\n4 5 6\n");
    write(d / "empty.ply", "");
    write(d / "truncated.ply", ply_header(5) + "1 2 3\n");
    write(d / "truncated_binary.ply", ply_header(100, true) + "abc");
    write(d / "nan.ply", ply_header(3) + "1 2 3\nnan 0 0\n4 5 6\n");
    write(d / "huge.ply", ply_header(3) + "1 2 3\n1e30 0 0\n4 5 6\n");
    write(d / "nan_binary.ply", ply_header(2, true) + binary_floats({1, 2, 3, NAN, 0, 0}));
    write(d / "image.ply", png_bytes(cv::Mat(8, 8, CV_8UC1, cv::Scalar(3))));
    write(d / "text.pcd", "just some text\nnot a header\n");
    PointCloud cloud;
    for (int i = 0; i < 100; ++i) cloud.points.emplace_back(0.01f * i, 1.0f, 2.0f);
    io::write_pcd(d / "compressed.pcd", cloud, io::PcdFormat::kBinaryCompressed);
    const std::string pcd = read(d / "compressed.pcd");
    write(d / "truncated_compressed.pcd", pcd.substr(0, pcd.size() - 40));
    write(d / "huge.pcd",
          "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
          "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5e20 6\n");
    write(d / "empty.mmap", "");
    write(d / "wrong.mmap", read(d / "ok.ply"));
    write(d / "wrong.bt", "x");
    write(d / "a_file", "not a folder");
    for (const char* damage : {"8bit", "non-monotonic", "missing-image", "truncated-png", "size",
                               "three-fields", "camera-key", "camera-binary", "second-8bit"}) {
      write_recording(d / (std::string("rec_") + damage), damage);
    }
    io::write_rig_config(d / "mono.yaml", io::tum_freiburg1_rig());
    for (const char* side : {"left", "right"}) {
      for (int i = 0; i < 2; ++i) {
        write(d / side / (std::to_string(i) + ".png"), png_bytes(cv::Mat(480, 640, CV_8UC1)));
      }
    }
    write(d / "times.txt", "5.0\n4.0\n");
    // Previous outputs a failed run must leave as they were.
    write(d / "previous.ply", "previous cloud\n");
    write(d / "previous.mmap", "previous map\n");
    write(d / "previous.png", "previous plot\n");
    write(d / "previous_folder" / "depth.txt", "previous list\n");
    write(d / "previous_folder" / "depth" / "0.png", "previous image\n");
  }

  void expect(const BadInput& c) {
    const std::string args = expand(c.args, dir_.string());
    const CliResult r = run_cli("-q " + args);
    EXPECT_EQ(r.exit_code, c.exit_code) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(expand(c.needle, dir_.string())), std::string::npos) << args << "\n"
                                                                                 << r.output;
    if (c.exit_code == 1 && c.one_line) {
      EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << args << "\n" << r.output;
      EXPECT_EQ(r.output.rfind("minemap: error: ", 0), 0u) << args << "\n" << r.output;
    }
    for (const std::string& p : c.absent) {
      EXPECT_FALSE(fs::exists(expand(p, dir_.string()))) << args << ": left " << p;
    }
    for (const std::string& p : c.intact) {
      const fs::path file = expand(p, dir_.string());
      EXPECT_EQ(read(file).rfind("previous ", 0), 0u) << args << ": " << p << " was changed";
    }
  }

  void expect_all(const std::vector<BadInput>& cases) {
    for (const BadInput& c : cases) expect(c);
  }

  // No staging folder or temporary file of a failed run is left anywhere.
  void TearDown() override {
    for (const fs::directory_entry& e : fs::recursive_directory_iterator(dir_)) {
      const std::string name = e.path().filename().string();
      EXPECT_EQ(name.find(".partial."), std::string::npos) << "staging left: " << e.path();
      EXPECT_EQ(name.find(".tmp."), std::string::npos) << "temporary file left: " << e.path();
    }
  }

  fs::path dir_;
};

// Trajectories (eval).
std::vector<BadInput> trajectory_cases() {
  return {
      {"eval ape {d}/gt.txt {d}/missing.txt", 1, "{d}/missing.txt: file not found"},
      {"eval ape {d}/gt.txt {d}/empty.txt", 1, "empty.txt: holds no poses"},
      {"eval ape {d}/gt.txt {d}/truncated.txt", 1, "truncated.txt:2: expected 8 fields"},
      {"eval rpe {d}/non_monotonic.txt {d}/gt.txt", 1, "non_monotonic.txt:3: timestamp 2"},
      {"eval ape {d}/gt.txt {d}/nan.txt", 1, "nan.txt:2: ty 'nan' is not finite"},
      {"eval ape {d}/gt.txt {d}/huge.txt", 1, "huge.txt:2: tx 1e+300 is beyond"},
      {"eval ape {d}/gt.txt {d}/bad_quaternion.txt", 1, "bad_quaternion.txt:2: quaternion norm"},
      {"eval ape {d}/gt.txt {d}/image.txt", 1, "image.txt:1:"},
      {"eval ape {d}/gt.txt {d}/folder.txt", 1, "folder.txt: is a folder"},
      {"eval ape {d}/gt.txt {d}/nan.txt --plot {d}/previous.png",
       1,
       "nan.txt:2",
       {},
       {"{d}/previous.png"}},
      {"eval ape {d}/gt.txt {d}/gt.txt --plot {d}/a_file/plot.png", 1, "a_file is not a folder"},
  };
}

// Point clouds (cloud convert, map).
std::vector<BadInput> cloud_cases() {
  return {
      {"cloud convert {d}/empty.ply {d}/out.ply", 1, "empty.ply: not a PLY file", {"{d}/out.ply"}},
      {"cloud convert {d}/truncated.ply {d}/previous.ply",
       1,
       "truncated.ply",
       {},
       {"{d}/previous.ply"}},
      {"cloud convert {d}/truncated_binary.ply {d}/out.pcd",
       1,
       "truncated_binary.ply: file ends",
       {"{d}/out.pcd"}},
      {"cloud convert {d}/nan.ply {d}/previous.ply",
       1,
       "nan.ply: vertex 1: x nan is not finite",
       {},
       {"{d}/previous.ply"}},
      {"cloud convert {d}/nan_binary.ply {d}/out.ply",
       1,
       "nan_binary.ply: vertex 1: x nan",
       {"{d}/out.ply"}},
      {"cloud convert {d}/huge.ply {d}/out.ply",
       1,
       "huge.ply: vertex 1: x 1e+30 is beyond",
       {"{d}/out.ply"}},
      {"cloud convert {d}/image.ply {d}/out.ply", 1, "image.ply: not a PLY file", {"{d}/out.ply"}},
      {"cloud convert {d}/text.pcd {d}/out.ply", 1, "text.pcd:1:", {"{d}/out.ply"}},
      {"cloud convert {d}/truncated_compressed.pcd {d}/out.ply",
       1,
       "truncated_compressed.pcd",
       {"{d}/out.ply"}},
      {"map convert {d}/huge.pcd --origin 0,0,0 --out {d}/previous.mmap",
       1,
       "huge.pcd: point 1: y 5e+20 is beyond",
       {},
       {"{d}/previous.mmap"}},
      {"map insert --cloud {d}/nan.ply --origin 0,0,0 --out {d}/out.mmap",
       1,
       "nan.ply: vertex 1",
       {"{d}/out.mmap"}},
      {"map convert {d}/ok.ply --origin 0,nan,0 --out {d}/out.mmap",
       1,
       "--origin '0,nan,0'",
       {"{d}/out.mmap"}},
      {"cloud convert {d}/ok.ply {d}/a_file/out.ply", 1, "a_file is not a folder"},
      {"cloud convert {d}/ok.ply /proc/minemap-out.ply", 1, "/proc/minemap-out.ply"},
      {"map convert {d}/ok.ply --origin 0,0,0 --out /sys/minemap.mmap", 1, "/sys/minemap.mmap"},
  };
}

// Map files.
std::vector<BadInput> map_file_cases() {
  return {
      {"map info {d}/empty.mmap", 1, "empty.mmap: not a minemap map file"},
      {"map info {d}/wrong.mmap", 1, "wrong.mmap: not a minemap map file"},
      {"map export {d}/wrong.bt --format ply --out {d}/out.ply",
       1,
       "wrong.bt: not an OctoMap",
       {"{d}/out.ply"}},
  };
}

// Recordings (cloud fuse, slam, depth filter).
std::vector<BadInput> recording_cases() {
  return {
      {"cloud fuse --dataset {d}/rec_8bit --camera tum-fr1 --out {d}/out.ply",
       1,
       "depth/0.png: depth image is 8-bit, expected 16-bit",
       {"{d}/out.ply"}},
      {"slam --dataset {d}/rec_non-monotonic --camera tum-fr1 --out {d}/slam",
       1,
       "depth.txt:2: timestamp",
       {"{d}/slam"}},
      {"cloud fuse --dataset {d}/rec_missing-image --camera tum-fr1 --out {d}/out.ply",
       1,
       "rgb/1.png: image not found",
       {"{d}/out.ply"}},
      {"cloud fuse --dataset {d}/rec_truncated-png --camera tum-fr1 --out {d}/out.ply",
       1,
       "rgb/1.png: cannot decode image",
       {"{d}/out.ply"}},
      {"slam --dataset {d}/rec_size --camera tum-fr1 --out {d}/slam", 1, "rgb/0.png", {"{d}/slam"}},
      {"slam --dataset {d}/rec_camera-key --out {d}/slam",
       1,
       "camera.yaml: key 'depth_camera.fx' is missing",
       {"{d}/slam"}},
      {"cloud fuse --dataset {d}/rec_camera-binary --out {d}/out.ply",
       1,
       "camera.yaml",
       {"{d}/out.ply"}},
      {"slam --dataset {d}/rec_8bit --camera tum-fr1 --out {d}/a_file", 1, "a_file"},
      {"depth filter --dataset {d}/rec_8bit --out {d}/filtered",
       1,
       "depth/0.png: depth image is 8-bit",
       {"{d}/filtered"}},
      {"depth filter --dataset {d}/rec_three-fields --out {d}/filtered",
       1,
       "depth.txt:1: expected 2",
       {"{d}/filtered"}},
      {"depth filter --dataset {d}/rec_second-8bit --out {d}/filtered",
       1,
       "depth/1.png: depth image is 8-bit",
       {"{d}/filtered"}},
      {"depth filter --dataset {d}/rec_second-8bit --out {d}/previous_folder",
       1,
       "depth/1.png: depth image is 8-bit",
       {"{d}/previous_folder/rgb.txt"},
       {"{d}/previous_folder/depth.txt", "{d}/previous_folder/depth/0.png"}},
  };
}

// Stereo (depth stereo).
std::vector<BadInput> stereo_cases() {
  return {
      {"depth stereo --left {d}/left --right {d}/right --rig {d}/mono.yaml --out {d}/tum",
       1,
       "mono.yaml: key 'stereo' is missing",
       {"{d}/tum"}},
      {"depth stereo --left {d}/left --right {d}/right --rig {d}/mono.yaml --times {d}/times.txt "
       "--out {d}/tum",
       1,
       "mono.yaml",
       {"{d}/tum"}},
  };
}

// Unknown flags and bad choices: usage errors.
std::vector<BadInput> usage_cases() {
  return {
      {"eval ape {d}/gt.txt {d}/gt.txt --no-such-flag", 2, "--no-such-flag"},
      {"cloud convert {d}/ok.ply {d}/out.ply --voxels 3", 2, "--voxels", {"{d}/out.ply"}},
      {"map convert {d}/ok.ply --origin 0,0,0 --out {d}/out.mmap --resolutoin 1",
       2,
       "--resolutoin",
       {"{d}/out.mmap"}},
      {"slam --dataset {d}/rec_8bit --camera tum-fr1 --out {d}/slam --fetures 9",
       2,
       "--fetures",
       {"{d}/slam"}},
      {"depth filter --dataset {d}/rec_8bit --out {d}/filtered --filters median --max-hole 3",
       2,
       "'spatial' is not in --filters",
       {"{d}/filtered"}},
  };
}

const std::vector<std::pair<const char*, std::vector<BadInput> (*)()>> kGroups = {
    {"trajectories", trajectory_cases}, {"point clouds", cloud_cases},
    {"map files", map_file_cases},      {"recordings", recording_cases},
    {"stereo", stereo_cases},           {"usage", usage_cases}};

TEST(BadInputMatrixSize, HasAtLeastThirtyCases) {
  std::size_t cases = 0;
  for (const auto& group : kGroups) cases += group.second().size();
  EXPECT_GE(cases, 30u);
}

TEST_F(BadInputMatrix, Trajectories) { expect_all(trajectory_cases()); }
TEST_F(BadInputMatrix, PointClouds) { expect_all(cloud_cases()); }
TEST_F(BadInputMatrix, MapFiles) { expect_all(map_file_cases()); }
TEST_F(BadInputMatrix, Recordings) { expect_all(recording_cases()); }
TEST_F(BadInputMatrix, Stereo) { expect_all(stereo_cases()); }
TEST_F(BadInputMatrix, UsageErrors) { expect_all(usage_cases()); }

}  // namespace
}  // namespace minemap::test
