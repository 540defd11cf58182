// `sim roadway|scan --force` as a user meets it: it removes only what a recording writes.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "minemap/io/tum_dataset.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::test {
namespace {

namespace fs = std::filesystem;

TEST(SimForce, RemovesOnlyWhatARecordingWrites) {
  const fs::path dir = scratch_dir() / "rec";
  const std::string sim = "-q sim roadway --length 10 --no-furniture --out " + dir.string();
  ASSERT_EQ(run_cli(sim + " --frames 3 --stereo").exit_code, 0);
  ASSERT_TRUE(fs::exists(dir / "left" / "000002.png"));
  std::ofstream(dir / "notes.txt") << "mine\n";
  fs::create_directories(dir / "calibration");
  std::ofstream(dir / "calibration" / "rig.yaml") << "mine\n";
  std::ofstream(dir / "rgb" / "README.txt") << "mine\n";
  std::ofstream(dir / "depth" / "best.png") << "mine\n";

  const CliResult r = run_cli(sim + " --frames 2 --force");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* kept : {"notes.txt", "calibration/rig.yaml", "rgb/README.txt", "depth/best.png"})
    EXPECT_TRUE(fs::exists(dir / kept)) << kept << " was deleted";
  EXPECT_TRUE(fs::is_directory(dir / "left"));  // a folder is never removed
  for (const char* gone : {"rgb/000002.png", "depth/000002.png", "left/000000.png",
                           "right/000001.png", "left.txt", "right.txt"}) {
    EXPECT_FALSE(fs::exists(dir / gone)) << gone << " of the previous recording is left";
  }
  EXPECT_EQ(io::read_tum_list(dir / "rgb.txt").size(), 2u);
  EXPECT_TRUE(fs::exists(dir / "rgb" / "000001.png"));
  const CliResult help = run_cli("sim roadway --help");
  EXPECT_NE(help.output.find("everything else is kept"), std::string::npos) << help.output;
}

}  // namespace
}  // namespace minemap::test
