// minemap on a rosbag made from TUM fr1 frames with TUM's own topics, types and encodings:
// `slam --bag` gives the folder's trajectory exactly (the default offline mode is
// deterministic), `dataset from-bag` gives back a folder that runs the same, and bad bags
// end with one line naming the bag and topic, exit 1.

#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap {
namespace {

namespace fs = std::filesystem;

// The first frames of fr1_rpy (the shared data's only fr1 sequence with images; fr1_xyz has
// only its lists): enough for SLAM to make keyframes, quick enough for every CI run.
constexpr int kFrames = 90;

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string last_line(const std::string& output) {
  std::string trimmed = output;
  while (!trimmed.empty() && trimmed.back() == '\n') trimmed.pop_back();
  return trimmed.substr(trimmed.find_last_of('\n') + 1);
}

class BagCli : public ::testing::Test {
 protected:
  void make_bag(const fs::path& data) {
    dir_ = test::scratch_dir();
    bag_ = dir_ / "fr1.bag";
    const test::CliResult r =
        test::run_cli("dataset to-bag --dataset " + data.string() + " --camera tum-fr1 --out " +
                      bag_.string() + " --max-frames " + std::to_string(kFrames));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  fs::path dir_, bag_;
};

TEST_F(BagCli, WritesTumTopicsTypesAndEncodings) {
  MINEMAP_REQUIRE_DATA(data, "tum_rgbd_freiburg1_rpy");
  make_bag(data);
  rosbag::Bag bag(bag_.string());
  std::map<std::string, std::string> types;
  for (const rosbag::ConnectionInfo* c : rosbag::View(bag).getConnections()) {
    types[c->topic] = c->datatype;
  }
  EXPECT_EQ(types["/camera/rgb/image_color"], "sensor_msgs/Image");
  EXPECT_EQ(types["/camera/depth/image"], "sensor_msgs/Image");
  EXPECT_EQ(types["/camera/rgb/camera_info"], "sensor_msgs/CameraInfo");
  std::map<std::string, std::set<std::string>> encodings;
  std::size_t images = 0;
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    if (const auto image = m.instantiate<sensor_msgs::Image>()) {
      encodings[m.getTopic()].insert(image->encoding);
      EXPECT_EQ(m.getTime(), image->header.stamp);
      ++images;
    }
  }
  EXPECT_EQ(images, 2u * kFrames);
  EXPECT_EQ(encodings["/camera/rgb/image_color"], std::set<std::string>{"rgb8"});
  EXPECT_EQ(encodings["/camera/depth/image"], std::set<std::string>{"32FC1"});
}

TEST_F(BagCli, SlamOnTheBagIsSlamOnTheFolder) {
  MINEMAP_REQUIRE_DATA(data, "tum_rgbd_freiburg1_rpy");
  make_bag(data);
  const std::string frames = " --max-frames " + std::to_string(kFrames);
  test::CliResult r = test::run_cli("slam --dataset " + data.string() + " --camera tum-fr1" +
                                    frames + " --out " + (dir_ / "folder").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_cli("slam --bag " + bag_.string() + " --camera tum-fr1 --out " +
                    (dir_ / "bag").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string folder = read_text(dir_ / "folder" / "trajectory.txt");
  EXPECT_GT(std::count(folder.begin(), folder.end(), '\n'), kFrames * 9 / 10);
  EXPECT_EQ(read_text(dir_ / "bag" / "trajectory.txt"), folder);  // identical, byte for byte
  EXPECT_EQ(read_text(dir_ / "bag" / "keyframes.txt"),
            read_text(dir_ / "folder" / "keyframes.txt"));
}

TEST_F(BagCli, FromBagGivesAFolderThatRunsTheSame) {
  MINEMAP_REQUIRE_DATA(data, "tum_rgbd_freiburg1_rpy");
  make_bag(data);
  const fs::path folder = dir_ / "tum";
  test::CliResult r =
      test::run_cli("dataset from-bag " + bag_.string() + " --out " + folder.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_TRUE(fs::exists(folder / "camera.yaml"));
  // The stamps are TUM's own file names.
  const std::string original = read_text(data / "rgb.txt");
  const std::string rgb = read_text(folder / "rgb.txt");
  const std::string first = rgb.substr(rgb.find("\n1") + 1, 17);
  EXPECT_NE(original.find(first + " rgb/" + first + ".png"), std::string::npos) << first;
  // Camera from the CameraInfo in both runs.
  r = test::run_cli("slam --dataset " + folder.string() + " --out " + (dir_ / "a").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_cli("slam --bag " + bag_.string() + " --out " + (dir_ / "b").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(read_text(dir_ / "a" / "trajectory.txt"), read_text(dir_ / "b" / "trajectory.txt"));
}

TEST_F(BagCli, BadBagsEndWithOneLineNamingBagAndTopic) {
  MINEMAP_REQUIRE_DATA(data, "tum_rgbd_freiburg1_rpy");
  make_bag(data);
  const std::string out = " --out " + (dir_ / "out").string();
  test::CliResult r = test::run_cli("slam --bag " + bag_.string() +
                                    " --camera tum-fr1 --rgb-topic /oak/rgb/image_raw" + out);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_EQ(last_line(r.output).rfind(
                "minemap: error: " + bag_.string() + ": /oak/rgb/image_raw: no such topic", 0),
            0u)
      << r.output;
  r = test::run_cli("run --bag " + bag_.string() + " --camera-info-topic /nope" + out);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(last_line(r.output).find(bag_.string() + ": /nope: no such topic"), std::string::npos)
      << r.output;
  const fs::path cut = dir_ / "cut.bag";
  {
    const std::string bytes = read_text(bag_);
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  }
  r = test::run_cli("slam --bag " + cut.string() + " --camera tum-fr1" + out);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_EQ(last_line(r.output).rfind("minemap: error: " + cut.string() + ": ", 0), 0u) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "out"));
  r = test::run_cli("dataset from-bag " + cut.string() + " --out " + (dir_ / "t").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "t"));
  // Usage errors: no recording, or both.
  EXPECT_EQ(test::run_cli("slam --camera tum-fr1" + out).exit_code, 2);
  EXPECT_EQ(
      test::run_cli("slam --dataset " + data.string() + " --bag " + bag_.string() + out).exit_code,
      2);
  EXPECT_EQ(test::run_cli("slam --rgb-topic /x --dataset " + data.string() + out).exit_code, 2);
}

}  // namespace
}  // namespace minemap
