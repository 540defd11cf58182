// Recordings on disk: TUM layout read back by the io module, byte-identical
// from the same seed, and a ground-truth occupancy consistent with the world.

#include "minemap/sim/recording.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include "minemap/core/error.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/sim/occupancy_grid.hpp"
#include "support/test_data.hpp"

namespace minemap::sim {
namespace {

namespace fs = std::filesystem;

RecordingConfig short_recording(std::uint64_t seed) {
  RecordingConfig config;
  config.roadway.seed = seed;
  config.roadway.length_m = 15.0;
  config.render.seed = seed;
  config.motion.max_frames = 8;
  return config;
}

std::string contents(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(SimRecording, ReadsBackAsATumDatasetWithGroundTruth) {
  const fs::path dir = test::scratch_dir();
  RecordingConfig config = short_recording(21);
  config.stereo = config.ir_pattern = true;
  const RecordingSummary summary = write_recording(dir, config);
  EXPECT_EQ(summary.frames, 8u);
  const io::TumDataset dataset = io::TumDataset::open(dir);
  ASSERT_EQ(dataset.size(), 8u);
  ASSERT_TRUE(dataset.groundtruth().has_value());
  EXPECT_EQ(dataset.groundtruth()->size(), 8u);
  const io::RgbdFrame frame = dataset.load(3);
  EXPECT_EQ(frame.rgb.cols, 640);
  EXPECT_EQ(frame.depth_m.rows, 480);
  EXPECT_GT(cv::countNonZero(frame.depth_m), 640 * 480 / 2);
  const io::RigConfig rig = io::read_rig_config(dir / "camera.yaml");
  EXPECT_DOUBLE_EQ(rig.depth_camera.fx, oak_rgb_camera().fx);
  ASSERT_TRUE(rig.stereo.has_value());
  EXPECT_NEAR(rig.stereo->right_from_left.translation().norm(), 0.075, 1e-12);
  EXPECT_TRUE(fs::exists(dir / "left" / "000007.png"));
  EXPECT_TRUE(fs::exists(dir / "metadata.json"));
}

TEST(SimRecording, SameSeedGivesByteIdenticalFiles) {
  const fs::path a = test::scratch_dir() / "a", b = test::scratch_dir() / "b";
  RecordingConfig config = short_recording(22);
  config.render.dust_density = 0.4;
  config.render.motion_blur_samples = 2;
  (void)write_recording(a, config);
  (void)write_recording(b, config);
  int compared = 0;
  for (const auto& entry : fs::recursive_directory_iterator(a)) {
    if (!entry.is_regular_file()) continue;
    const fs::path other = b / fs::relative(entry.path(), a);
    ASSERT_TRUE(fs::exists(other)) << other;
    EXPECT_EQ(contents(entry.path()), contents(other)) << entry.path();
    ++compared;
  }
  EXPECT_GT(compared, 16);
  const fs::path c = test::scratch_dir() / "c";
  config.render.seed = 23;
  (void)write_recording(c, config);
  EXPECT_NE(contents(a / "rgb" / "000004.png"), contents(c / "rgb" / "000004.png"));
}

// A second pass through the same world: --motion-seed changes the rig's sway, bounce and
// wobble, not the world; the world's seed is the default.
TEST(SimRecording, MotionSeedMovesThePathNotTheWorld) {
  const fs::path a = test::scratch_dir() / "a", b = test::scratch_dir() / "b",
                 c = test::scratch_dir() / "c";
  RecordingConfig config = short_recording(25);
  config.motion.max_frames = 3;
  (void)write_recording(a, config);
  config.motion_seed = 25;  // the default, given
  (void)write_recording(b, config);
  config.motion_seed = 26;
  (void)write_recording(c, config);
  EXPECT_EQ(contents(a / "groundtruth.txt"), contents(b / "groundtruth.txt"));
  EXPECT_NE(contents(a / "groundtruth.txt"), contents(c / "groundtruth.txt"));
  const auto meta = [](const fs::path& dir) {
    return nlohmann::json::parse(contents(dir / "metadata.json"));
  };
  EXPECT_EQ(meta(a)["roadway_config"], meta(c)["roadway_config"]);
  EXPECT_EQ(meta(a)["world"], meta(c)["world"]);
  EXPECT_EQ(meta(a)["rig"]["motion_seed"], 25);
  EXPECT_EQ(meta(c)["rig"]["motion_seed"], 26);
  // The paths differ by the wobble only: centimetres, not another route.
  const auto first = [](const fs::path& dir) {
    return io::TumDataset::open(dir).groundtruth()->front().world_from_camera.translation();
  };
  const double apart = (first(a) - first(c)).norm();
  EXPECT_GT(apart, 1e-4);
  EXPECT_LT(apart, 0.5);
}

TEST(SimRecording, OccupancyMatchesTheWorldAndRoundTrips) {
  RoadwayConfig config;
  config.length_m = 15.0;
  config.seed = 24;
  const Roadway roadway = generate_roadway(config);
  const OccupancyGrid grid = ground_truth_occupancy(roadway.world, 0.1);
  const fs::path file = test::scratch_dir() / "occupancy.mmocc";
  write_occupancy_grid(file, grid);
  const OccupancyGrid back = read_occupancy_grid(file);
  EXPECT_EQ(back.size, grid.size);
  EXPECT_EQ(back.states, grid.states);
  EXPECT_DOUBLE_EQ(back.resolution_m, 0.1);
  std::array<int, 3> counts{};
  const double half = 0.5 * std::sqrt(3.0) * grid.resolution_m;
  for (int z = 0; z < grid.size.z(); ++z) {
    for (int y = 0; y < grid.size.y(); ++y) {
      for (int x = 0; x < grid.size.x(); ++x) {
        const VoxelState s = grid.states[grid.index(x, y, z)];
        ++counts[static_cast<std::size_t>(s)];
        const double d = roadway.world.distance(grid.center(x, y, z));
        if (s == VoxelState::kFree) {
          ASSERT_GT(d, half);
        }
        if (s == VoxelState::kOutside) {
          ASSERT_LT(d, -half);
        }
      }
    }
  }
  EXPECT_GT(counts[0], 0);
  EXPECT_GT(counts[1], counts[2] / 4);
  EXPECT_GT(counts[2], 0);
  // Surface points found by ray casting fall in occupied voxels.
  const Eigen::Vector3d eye(3.0, 0.0, 1.5);
  for (int k = 0; k < 100; ++k) {
    const double a = 0.0628 * k;
    const Eigen::Vector3d d(std::cos(a), std::sin(a), 0.3 * std::sin(3 * a));
    const Hit hit = roadway.world.cast(eye, d.normalized());
    EXPECT_EQ(grid.state_at(eye + hit.t * d.normalized()), VoxelState::kOccupied);
  }
  EXPECT_EQ(grid.state_at(eye), VoxelState::kFree);
}

TEST(SimRecording, CorruptOccupancyFilesAreRejected) {
  const fs::path dir = test::scratch_dir();
  std::ofstream(dir / "bad.mmocc") << "not an occupancy file\n";
  EXPECT_THROW((void)read_occupancy_grid(dir / "bad.mmocc"), InputError);
  std::ofstream(dir / "short.mmocc") << "minemap-occupancy 1\nresolution 0.1\norigin 0 0 0\n"
                                        "size 4 4 4\nend_header\n";
  try {
    (void)read_occupancy_grid(dir / "short.mmocc");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("short.mmocc: data ends after 0 of 64"), std::string::npos)
        << e.what();
  }
}

TEST(SimRecording, NonEmptyOutputFolderNeedsOverwrite) {
  const fs::path dir = test::scratch_dir();
  std::ofstream(dir / "something.txt") << "x";
  EXPECT_THROW(prepare_output_folder(dir, false), InputError);
  EXPECT_NO_THROW(prepare_output_folder(dir, true));
}

}  // namespace
}  // namespace minemap::sim
