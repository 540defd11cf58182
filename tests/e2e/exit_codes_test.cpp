// The exit-code rule of the README, command by command: 2 when the command line does not
// match the command's flags (unknown flag, missing required flag, a value outside the listed
// choices or ranges); 1 for everything found after that, a missing input file first of all,
// with a one-line message naming it.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::test {
namespace {

namespace fs = std::filesystem;

struct Case {
  std::string args;
  int exit_code;
  std::string needle;  // must appear in the output ("" for usage errors)
};

void expect_case(const Case& c) {
  const CliResult r = run_cli("-q " + c.args);
  EXPECT_EQ(r.exit_code, c.exit_code) << c.args << "\n" << r.output;
  if (!c.needle.empty()) {
    EXPECT_NE(r.output.find(c.needle), std::string::npos) << c.args << "\n" << r.output;
  }
  if (c.exit_code == 1) {
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << c.args << "\n" << r.output;
  }
}

const std::vector<std::string> kCommands = {
    "eval ape",       "eval rpe",      "cloud fuse",      "cloud convert", "slam",
    "map insert",     "map convert",   "map info",        "map export",    "sim roadway",
    "sim scan",       "calib board",   "calib mono",      "calib stereo",  "calib rgbd",
    "depth stereo",   "depth filter",  "bench occupancy", "demo",          "feasible grid",
    "feasible check", "feasible plan", "feasible esdf",   "run",           "map integrate"};

TEST(ExitCodes, AnUnknownFlagIsAUsageErrorForEveryCommand) {
  for (const std::string& command : kCommands) expect_case({command + " --no-such-flag", 2, ""});
}

TEST(ExitCodes, AMissingInputFileIsBadInputForEveryCommandThatReadsOne) {
  const fs::path dir = scratch_dir();
  const std::string missing = (dir / "missing").string();
  const std::string out = " --out " + (dir / "out").string();
  const std::vector<Case> cases = {
      {"eval ape " + missing + ".txt " + missing + "2.txt", 1, missing + ".txt"},
      {"eval rpe " + missing + ".txt " + missing + "2.txt", 1, missing + ".txt"},
      {"cloud fuse --dataset " + missing + out + ".ply", 1, missing},
      {"cloud fuse --dataset " + dir.string() + " --camera " + missing + ".yaml" + out + ".ply", 1,
       missing + ".yaml"},
      {"cloud convert " + missing + ".ply " + (dir / "out.ply").string(), 1, missing + ".ply"},
      {"slam --dataset " + missing + out, 1, missing},
      {"map insert --cloud " + missing + ".ply --origin 0,0,0" + out + ".mmap", 1,
       missing + ".ply"},
      {"map convert " + missing + ".ply --origin 0,0,0" + out + ".mmap", 1, missing + ".ply"},
      {"map info " + missing + ".mmap", 1, missing + ".mmap"},
      {"map export " + missing + ".mmap --format bt" + out + ".bt", 1, missing + ".mmap"},
      {"sim scan --cloud " + missing + ".pcd" + out, 1, missing + ".pcd"},
      {"calib mono --images " + missing + out + ".yaml", 1, missing},
      {"calib stereo --images " + missing + out + ".yaml", 1, missing},
      {"calib rgbd --images " + missing + out + ".yaml", 1, missing},
      {"depth stereo --left " + missing + " --right " + missing + " --rig " + missing + ".yaml" +
           out,
       1, missing},
      {"depth filter --dataset " + missing + out, 1, missing},
      {"feasible esdf --map " + missing + ".mmap" + out + ".esdf", 1, missing + ".mmap"},
      {"run --dataset " + missing + " --camera tum-fr1" + out, 1, missing},
      {"run --dataset " + dir.string() + " --camera " + missing + ".yaml" + out, 1,
       missing + ".yaml"},
      {"map integrate --dataset " + missing + " --camera tum-fr1 --trajectory " + missing + ".txt" +
           out + ".mmap",
       1, missing},
      {"feasible check --map " + missing + ".mmap --vehicle " + missing + ".yaml --pose 0,0,0", 1,
       missing},
  };
  for (const Case& c : cases) expect_case(c);
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(ExitCodes, AMissingRequiredFlagOrABadChoiceIsAUsageError) {
  const std::vector<Case> cases = {
      {"eval ape onlyone", 2, ""},
      {"eval rpe a b --delta-unit km", 2, ""},
      {"eval rpe a b --delta 0.5", 2, "--delta"},
      {"cloud fuse --out x.ply", 2, ""},
      {"slam --dataset d", 2, ""},
      {"map export m.mmap --format obj --out x", 2, ""},
      {"sim roadway --light purple --out x", 2, ""},
      {"depth filter --dataset d --out o --filters median,blur", 2, "unknown stage 'blur'"},
      {"depth filter --dataset d --out o --median 4", 2, "--median"},
      {"bench occupancy --threads 0", 2, ""},
  };
  for (const Case& c : cases) expect_case(c);
}

}  // namespace
}  // namespace minemap::test
