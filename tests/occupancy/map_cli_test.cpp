// `minemap map ...` end to end: a dense cloud of a box room seen from its centre.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "minemap/io/ply.hpp"
#include "minemap/occupancy/map_file.hpp"
#include "minemap/occupancy/octomap_interop.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::occupancy {
namespace {

// Points on the walls of the box [-1, 1]^2 x [-0.5, 1], 1 cm apart.
PointCloud room_cloud() {
  PointCloud cloud;
  for (double a = -1.0; a <= 1.0; a += 0.01) {
    for (double b = -0.5; b <= 1.0; b += 0.01) {
      for (double side : {-1.0, 1.0}) {
        cloud.points.emplace_back(side, a, b);
        cloud.points.emplace_back(a, side, b);
      }
    }
  }
  return cloud;
}

struct Files {
  std::filesystem::path dir = test::scratch_dir();
  std::filesystem::path cloud = dir / "room.ply", map = dir / "room.mmap";
};

Files converted() {
  Files f;
  io::write_ply(f.cloud, room_cloud());
  const test::CliResult r =
      test::run_cli("map convert " + f.cloud.string() + " --origin 0.01,0.02,0.25 --out " +
                    f.map.string() + " --json");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return f;
}

TEST(MapCli, ConvertReportsTimeAndMemoryAndWritesALoadableMap) {
  const Files f = converted();
  const OccupancyMap map = load_map(f.map);
  // The wall x = 1 lies on a voxel face: its points fall on either side by rounding.
  EXPECT_TRUE(map.state(Eigen::Vector3d(0.99, 0.3, 0.2)) == VoxelState::kOccupied ||
              map.state(Eigen::Vector3d(1.01, 0.3, 0.2)) == VoxelState::kOccupied);
  EXPECT_EQ(map.state(Eigen::Vector3d(0.5, 0.3, 0.2)), VoxelState::kFree);
  EXPECT_EQ(map.state(Eigen::Vector3d(1.3, 0.3, 0.2)), VoxelState::kUnknown);
  const test::CliResult r =
      test::run_cli("-q map convert " + f.cloud.string() + " --origin 0,0,0.25 --out " +
                    (f.dir / "b.mmap").string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_GT(j["seconds"].get<double>(), 0.0);
  EXPECT_GT(j["memory_percent"].get<double>(), 0.0);
  EXPECT_EQ(j["points"].get<std::size_t>(), room_cloud().size());
}

TEST(MapCli, InsertInfoAndExportEveryFormat) {
  const Files f = converted();
  const std::string map2 = (f.dir / "two.mmap").string();
  test::CliResult r = test::run_cli(
      "map insert --cloud " + f.cloud.string() + " --origin 0.3,0,0.2 --cloud " + f.cloud.string() +
      " --origin -0.3,0,0.2 --map " + f.map.string() + " --out " + map2);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_cli("-q map info " + map2 + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json info = nlohmann::json::parse(r.output);
  EXPECT_GT(info["occupied_voxels"].get<std::size_t>(), 1000u);
  EXPECT_NEAR(info["bounds_max_m"][0].get<double>(), 1.05, 0.06);
  for (const std::string format : {"bt", "ot", "ply"}) {
    const std::string out = (f.dir / ("room." + format)).string();
    r = test::run_cli("map export " + map2 + " --format " + format + " --out " + out);
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  const OccupancyMap ours = load_map(map2);
  const OccupancyMap from_ot = read_octomap(f.dir / "room.ot");
  EXPECT_EQ(from_ot.stats().occupied_voxels, ours.stats().occupied_voxels);
  EXPECT_EQ(from_ot.stats().free_voxels, ours.stats().free_voxels);
  EXPECT_EQ(io::read_ply(f.dir / "room.ply").size(), ours.stats().occupied_voxels);
  r = test::run_cli("-q map info " + (f.dir / "room.bt").string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // liboctomap itself notes "Reading binary octree" on stderr before our JSON.
  EXPECT_EQ(nlohmann::json::parse(r.output.substr(r.output.find('{')))["occupied_voxels"]
                .get<std::size_t>(),
            ours.stats().occupied_voxels);
}

TEST(MapCli, BadInputFailsWithOneLineNamingTheCulprit) {
  const Files f = converted();
  const std::string out = " --out " + (f.dir / "x.mmap").string();
  const auto expect_error = [](const std::string& args, const std::string& what, int code = 1) {
    const test::CliResult r = test::run_cli(args);
    EXPECT_EQ(r.exit_code, code) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(what), std::string::npos) << args << "\n" << r.output;
  };
  expect_error("map convert " + f.cloud.string() + " --origin 1,2" + out, "--origin '1,2'");
  expect_error("map convert " + f.cloud.string() + " --origin 0,0,0 --resolution -1" + out,
               "resolution_m");
  expect_error("map insert --cloud " + f.cloud.string() + " --cloud " + f.cloud.string() +
                   " --origin 0,0,0" + out,
               "2 clouds and 1 origins");
  expect_error("map info " + f.cloud.string(), "not a minemap map file");
  expect_error("map info " + (f.dir / "missing.mmap").string(), "missing.mmap: file not found");
  expect_error("map export " + f.map.string() + " --format obj --out x.obj", "obj", 2);
  const std::filesystem::path txt = f.dir / "points.txt";
  std::ofstream(txt) << "1 2 3\n";
  expect_error("map convert " + txt.string() + " --origin 0,0,0" + out, "must end in .ply or .pcd");
  EXPECT_FALSE(std::filesystem::exists(f.dir / "x.mmap"));
}

}  // namespace
}  // namespace minemap::occupancy
