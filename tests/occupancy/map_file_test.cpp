#include "minemap/occupancy/map_file.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "minemap/core/error.hpp"
#include "scenes.hpp"
#include "support/test_data.hpp"

namespace minemap::occupancy {
namespace {

OccupancyMap tunnel_map() {
  OccupancyMap map;
  const cloud::RayGrid rays(test::small_camera());
  const Eigen::AlignedBox3d tunnel(Eigen::Vector3d(-5, -2.5, -1.5), Eigen::Vector3d(20, 2.5, 2.5));
  for (int i = 0; i < 3; ++i) {
    const Rigid3d pose = test::looking_along_x({0.4 * i, 0.2, 0.3}, 0.1 * i);
    map.integrate_depth(test::render_box_depth(tunnel, rays, pose), rays, pose);
  }
  return map;
}

void expect_same_voxels(const OccupancyMap& a, const OccupancyMap& b) {
  std::size_t n = 0;
  a.for_each_known_voxel([&](const VoxelKey& k, float v) {
    ASSERT_EQ(b.log_odds(k), v);
    ++n;
  });
  std::size_t m = 0;
  b.for_each_known_voxel([&](const VoxelKey&, float) { ++m; });
  EXPECT_EQ(n, m);
  EXPECT_GT(n, 1000u);
}

std::string load_error(const std::vector<unsigned char>& bytes, const std::filesystem::path& file) {
  {
    std::ofstream out(file, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  }
  try {
    (void)load_map(file);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(MapFile, RoundTripKeepsEveryVoxelAndTheConfig) {
  const OccupancyMap map = tunnel_map();
  const std::filesystem::path file = test::scratch_dir() / "tunnel.mmap";
  save_map(file, map);
  const OccupancyMap loaded = load_map(file);
  expect_same_voxels(map, loaded);
  EXPECT_EQ(loaded.config().resolution_m, map.config().resolution_m);
  EXPECT_EQ(loaded.config().max_range_m, map.config().max_range_m);
  EXPECT_EQ(encode_map(loaded), encode_map(map));
}

TEST(MapFile, MaxLikelihoodMapsUseTwoBitsPerVoxel) {
  OccupancyMap map = tunnel_map();
  const std::size_t full = encode_map(map).size();
  map.compress_max_likelihood();
  const std::vector<unsigned char> bytes = encode_map(map);
  EXPECT_LT(bytes.size() * 4, full) << full << " vs " << bytes.size();
  expect_same_voxels(map, decode_map(bytes, "ml.mmap"));
}

TEST(MapFile, TruncatedCorruptAndForeignFilesFailWithTheirReason) {
  const std::vector<unsigned char> bytes = encode_map(tunnel_map());
  const std::filesystem::path file = test::scratch_dir() / "bad.mmap";
  for (std::size_t cut :
       {std::size_t{0}, std::size_t{5}, std::size_t{30}, bytes.size() / 2, bytes.size() - 1}) {
    const std::string e =
        load_error({bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(cut)}, file);
    EXPECT_NE(e.find(file.string()), std::string::npos) << e;
    EXPECT_TRUE(e.find("truncated") != std::string::npos ||
                e.find("bad magic") != std::string::npos || e.find("checksum") != std::string::npos)
        << cut << ": " << e;
  }
  std::vector<unsigned char> flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  EXPECT_NE(load_error(flipped, file).find("checksum mismatch"), std::string::npos);
  std::vector<unsigned char> version = bytes;
  version[8] = 9;
  EXPECT_NE(load_error(version, file).find("version 9 is not supported"), std::string::npos);
  EXPECT_NE(load_error({'p', 'l', 'y', '\n'}, file).find("not a minemap map file"),
            std::string::npos);
  try {
    (void)load_map(file.parent_path() / "absent.mmap");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("absent.mmap: file not found"), std::string::npos)
        << e.what();
  }
}

TEST(MapFile, SavingOverAnExistingFileIsAtomic) {
  const std::filesystem::path dir = test::scratch_dir();
  const std::filesystem::path file = dir / "map.mmap";
  save_map(file, tunnel_map());
  const auto size = std::filesystem::file_size(file);
  EXPECT_THROW(save_map(dir / "no-such-folder" / "map.mmap", tunnel_map()), std::exception);
  EXPECT_EQ(std::filesystem::file_size(file), size);
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 1u) << "no temporary file may be left behind";
}

}  // namespace
}  // namespace minemap::occupancy
