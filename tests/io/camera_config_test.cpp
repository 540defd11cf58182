#include "minemap/io/camera_config.hpp"

#include <gtest/gtest.h>

#include "minemap/core/error.hpp"
#include "support/test_data.hpp"
#include "test_files.hpp"

namespace minemap::io {
namespace {

RigConfig full_rig() {
  RigConfig rig = tum_freiburg1_rig();
  rig.rgb_camera =
      PinholeCamera{1280, 800, 1000.0, 1001.0, 640.5, 400.5, {0.01, -0.02, 0.001, 0.0005, 0.0}};
  rig.rgb_from_depth =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY())),
              Eigen::Vector3d(-0.0375, 0.0, 0.001));
  rig.depth_scale = 1000.0;
  rig.color_readout_s = 0.031;
  const PinholeCamera mono{640, 400, 450.0, 450.0, 320.0, 200.0, {}};
  rig.stereo = StereoPair{mono, mono,
                          Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.075, 0, 0))};
  return rig;
}

void expect_same_camera(const PinholeCamera& a, const PinholeCamera& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_DOUBLE_EQ(a.fx, b.fx);
  EXPECT_DOUBLE_EQ(a.cy, b.cy);
  EXPECT_DOUBLE_EQ(a.distortion.k1, b.distortion.k1);
  EXPECT_DOUBLE_EQ(a.distortion.p2, b.distortion.p2);
}

TEST(RigConfig, RoundTripYamlAndJson) {
  const auto dir = test::scratch_dir();
  const RigConfig rig = full_rig();
  for (const char* name : {"rig.yaml", "rig.json"}) {
    write_rig_config(dir / name, rig);
    const RigConfig back = read_rig_config(dir / name);
    expect_same_camera(back.depth_camera, rig.depth_camera);
    ASSERT_TRUE(back.rgb_camera.has_value());
    expect_same_camera(*back.rgb_camera, *rig.rgb_camera);
    EXPECT_TRUE(back.rgb_from_depth.matrix().isApprox(rig.rgb_from_depth.matrix(), 1e-12));
    EXPECT_DOUBLE_EQ(back.depth_scale, 1000.0);
    EXPECT_DOUBLE_EQ(back.color_readout_s, 0.031);
    ASSERT_TRUE(back.stereo.has_value());
    EXPECT_NEAR(back.stereo->right_from_left.translation().norm(), 0.075, 1e-12);
  }
}

TEST(RigConfig, MinimalHandWrittenYaml) {
  const auto dir = test::scratch_dir();
  test::write_file(
      dir / "cam.yaml",
      "%YAML:1.0\ndepth_camera:\n  width: 640\n  height: 480\n  fx: 517.3\n  fy: 516.5\n"
      "  cx: 318.6\n  cy: 255.3\n");
  const RigConfig rig = read_rig_config(dir / "cam.yaml");
  EXPECT_DOUBLE_EQ(rig.depth_camera.fx, 517.3);
  EXPECT_DOUBLE_EQ(rig.depth_scale, 5000.0);
  EXPECT_DOUBLE_EQ(rig.color_readout_s, 0.0) << "global shutter unless the file says otherwise";
  EXPECT_FALSE(rig.rgb_camera.has_value());
}

TEST(RigConfig, ErrorsNameFileAndKey) {
  const auto dir = test::scratch_dir();
  test::write_file(
      dir / "nofx.yaml",
      "%YAML:1.0\ndepth_camera:\n  width: 640\n  height: 480\n  fy: 1\n  cx: 1\n  cy: 1\n");
  test::expect_input_error([&] { (void)read_rig_config(dir / "nofx.yaml"); },
                           {"nofx.yaml", "depth_camera.fx", "missing"});
  test::write_file(dir / "broken.json", "{ \"depth_camera\": { ");
  test::expect_input_error([&] { (void)read_rig_config(dir / "broken.json"); },
                           {"broken.json", "cannot parse"});
  test::write_file(dir / "neg.yaml",
                   "%YAML:1.0\ndepth_camera:\n  width: 640\n  height: 480\n  fx: -5\n  fy: 1\n  "
                   "cx: 1\n  cy: 1\n");
  test::expect_input_error([&] { (void)read_rig_config(dir / "neg.yaml"); }, {"fx"});
  test::write_file(dir / "readout.yaml",
                   "%YAML:1.0\ncolor_readout_s: -0.01\ndepth_camera:\n  width: 640\n  height: "
                   "480\n  fx: 5\n  fy: 5\n  cx: 1\n  cy: 1\n");
  test::expect_input_error([&] { (void)read_rig_config(dir / "readout.yaml"); },
                           {"readout.yaml", "color_readout_s"});
  test::expect_input_error([&] { (void)read_rig_config(dir / "absent.yaml"); },
                           {"absent.yaml", "not found"});
}

TEST(RigConfig, DepthSynchronizationAndNamedCameras) {
  const auto dir = test::scratch_dir();
  EXPECT_TRUE(RigConfig{}.depth_synchronized) << "a camera file without the key: together";
  const std::optional<RigConfig> fr1 = named_rig("tum-fr1");
  ASSERT_TRUE(fr1.has_value());
  EXPECT_DOUBLE_EQ(fr1->depth_camera.fx, 517.3);
  EXPECT_FALSE(fr1->depth_synchronized);
  EXPECT_DOUBLE_EQ(fr1->color_readout_s, kTumFreiburg1ReadoutS);
  EXPECT_FALSE(named_rig("tum-fr2").has_value());
  for (const char* name : {"fr1.yaml", "fr1.json"}) {
    write_rig_config(dir / name, *fr1);
    EXPECT_FALSE(read_rig_config(dir / name).depth_synchronized) << name;
  }
  test::write_file(dir / "sync.yaml",
                   "%YAML:1.0\ndepth_synchronized: 2\ndepth_camera:\n  width: 640\n  height: "
                   "480\n  fx: 5\n  fy: 5\n  cx: 1\n  cy: 1\n");
  test::expect_input_error([&] { (void)read_rig_config(dir / "sync.yaml"); },
                           {"sync.yaml", "depth_synchronized", "0 or 1"});
}

}  // namespace
}  // namespace minemap::io
