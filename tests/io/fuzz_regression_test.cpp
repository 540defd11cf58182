// Every input a fuzz harness (fuzz/) crashed on, fed again the way that harness feeds it:
// each must now end in a clean InputError (or, for a well-formed "valid-*" file, read). The inputs
// are the harnesses' own files, one folder per harness under tests/data/fuzz-regressions/.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "minemap/core/error.hpp"
#include "minemap/feasible/esdf_file.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/pcd.hpp"
#include "minemap/io/ply.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/io/vehicle_config.hpp"
#include "minemap/occupancy/map_file.hpp"
#include "minemap/occupancy/octomap_interop.hpp"
#include "minemap/sim/occupancy_grid.hpp"
#include "support/test_data.hpp"

namespace minemap {
namespace {

namespace fs = std::filesystem;

const fs::path kRegressions = fs::path(MINEMAP_SOURCE_DIR) / "tests/data/fuzz-regressions";

std::vector<std::uint8_t> bytes_of(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

fs::path write(const fs::path& dir, const std::string& name, fuzz::Bytes bytes) {
  const fs::path file = dir / name;
  std::ofstream(file, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  return file;
}

// The harness <name>_fuzzer.cpp's call, on the input's bytes.
void feed(const std::string& harness, const std::vector<std::uint8_t>& input, const fs::path& dir) {
  const fuzz::Bytes all(input);
  const fuzz::Bytes rest = all.empty() ? all : all.subspan(1);
  const std::string extension = all.empty() ? ".yaml" : fuzz::config_extension(all[0]);
  if (harness == "ply") (void)io::read_ply(write(dir, "input.ply", all));
  if (harness == "pcd") (void)io::read_pcd(write(dir, "input.pcd", all));
  if (harness == "tum_trajectory") (void)io::read_tum_trajectory(write(dir, "t.txt", all));
  if (harness == "rig_config") (void)io::read_rig_config(write(dir, "rig" + extension, rest));
  if (harness == "vehicle_config") {
    (void)io::read_vehicle_config(write(dir, "vehicle" + extension, rest));
  }
  if (harness == "octomap") (void)occupancy::read_octomap(write(dir, "input.bt", all));
  if (harness == "occupancy_grid") (void)sim::read_occupancy_grid(write(dir, "in.mmocc", all));
  if (harness == "map_file") {
    (void)occupancy::decode_map(fuzz::with_checksum(input.data(), input.size()), "input.mmap");
  }
  if (harness == "esdf_file") {
    const auto repaired = fuzz::with_checksum(input.data(), input.size());
    (void)feasible::load_distance_field(write(dir, "input.esdf", repaired));
  }
  if (harness == "tum_list") {
    const auto [rgb, depth] = fuzz::split_lists(all);
    (void)io::associate(io::read_tum_list(write(dir, "rgb.txt", rgb)),
                        io::read_tum_list(write(dir, "depth.txt", depth)), 0.02);
  }
}

TEST(FuzzRegressions, EveryInputThatCrashedAHarnessEndsInAnInputError) {
  ASSERT_TRUE(fs::is_directory(kRegressions)) << kRegressions;
  const fs::path dir = test::scratch_dir();
  std::size_t inputs = 0;
  for (const auto& folder : fs::directory_iterator(kRegressions)) {
    if (!folder.is_directory()) continue;
    const std::string harness = folder.path().filename().string();
    for (const auto& entry : fs::directory_iterator(folder.path())) {
      SCOPED_TRACE(entry.path().string());
      // "valid-*": a well-formed file that used to hang or crash the reader; it must now read.
      if (entry.path().filename().string().starts_with("valid-")) {
        EXPECT_NO_THROW(feed(harness, bytes_of(entry.path()), dir));
      } else {
        EXPECT_THROW(feed(harness, bytes_of(entry.path()), dir), InputError);
      }
      ++inputs;
    }
  }
  EXPECT_GT(inputs, 0u);
}

}  // namespace
}  // namespace minemap
