// `minemap vocab train` and `minemap slam --vocabulary` as a user meets them: a vocabulary
// trained on a recording's frames is used by a SLAM run; a folder without images, a missing
// folder and a file that is no vocabulary are refused with one line and exit code 1.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::test {
namespace {

namespace fs = std::filesystem;

TEST(VocabCli, TrainThenUseInSlam) {
  const fs::path dir = scratch_dir();
  const std::string rec = (dir / "rec").string();
  const CliResult sim = run_cli("-q sim roadway --out " + rec + " --length 25 --frames 30");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const std::string vocabulary = (dir / "v.mmvoc").string();
  const CliResult train =
      run_cli("vocab train --images " + rec + "/rgb --every 3 --depth 3 --out " + vocabulary);
  ASSERT_EQ(train.exit_code, 0) << train.output;
  EXPECT_NE(train.output.find("words from"), std::string::npos) << train.output;
  ASSERT_TRUE(fs::exists(vocabulary));
  const CliResult slam = run_cli("-q slam --dataset " + rec + " --vocabulary " + vocabulary +
                                 " --out " + (dir / "slam").string());
  ASSERT_EQ(slam.exit_code, 0) << slam.output;
  EXPECT_TRUE(fs::exists(dir / "slam" / "trajectory.txt"));
  // The committed vocabulary reads too.
  const CliResult committed = run_cli("-q slam --dataset " + rec +
                                      " --vocabulary config/vocabulary/minemap-v1.mmvoc --out " +
                                      (dir / "committed").string() + " --max-frames 5");
  EXPECT_EQ(committed.exit_code, 0) << committed.output;
}

TEST(VocabCli, BadInputIsRefusedWithOneLine) {
  const fs::path dir = scratch_dir();
  fs::create_directories(dir / "empty");
  const std::string out = (dir / "v.mmvoc").string();
  for (const std::string& args :
       {"vocab train --images " + (dir / "empty").string() + " --out " + out,
        "vocab train --images " + (dir / "missing").string() + " --out " + out}) {
    const CliResult r = run_cli(args);
    EXPECT_EQ(r.exit_code, 1) << args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  EXPECT_FALSE(fs::exists(out));
  {
    std::ofstream junk(dir / "junk.mmvoc");
    junk << "not a vocabulary";
  }
  const CliResult r =
      run_cli("-q sim roadway --out " + (dir / "rec").string() + " --length 25 --frames 3");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const CliResult slam =
      run_cli("slam --dataset " + (dir / "rec").string() + " --vocabulary " +
              (dir / "junk.mmvoc").string() + " --out " + (dir / "slam").string());
  EXPECT_EQ(slam.exit_code, 1) << slam.output;
  EXPECT_NE(slam.output.find("junk.mmvoc"), std::string::npos) << slam.output;
  EXPECT_FALSE(fs::exists(dir / "slam"));
}

}  // namespace
}  // namespace minemap::test
