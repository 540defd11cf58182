// `minemap slam --save / --load / --localize-only` as a user meets them: a map saved by one
// run goes on in the next, a localization-only pass leaves the file as it was, and a bad file
// or a wrong combination of flags is refused by the README's exit-code rule.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "minemap/io/trajectory_io.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap::test {
namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

nlohmann::json tracking(const fs::path& out) {
  std::ifstream in(out / "tracking.json");
  return nlohmann::json::parse(in);
}

TEST(SlamMapCli, SaveLoadAndLocalizeOnly) {
  const fs::path dir = scratch_dir();
  const std::string rec = (dir / "rec").string();
  const CliResult sim = run_cli("-q sim roadway --out " + rec + " --length 25 --frames 20");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const std::string map = (dir / "map.slam").string();

  const CliResult first = run_cli("-q slam --dataset " + rec + " --max-frames 12 --out " +
                                  (dir / "first").string() + " --save " + map);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  ASSERT_TRUE(fs::exists(map));

  // The second run goes on from the first: its reports count both runs' frames.
  const CliResult second = run_cli("-q slam --dataset " + rec + " --out " +
                                   (dir / "second").string() + " --load " + map);
  ASSERT_EQ(second.exit_code, 0) << second.output;
  EXPECT_EQ(tracking(dir / "second")["summary"]["frames"].get<int>(), 12 + 20);

  const std::string saved = read_text(map);
  const CliResult localize =
      run_cli("-q slam --dataset " + rec + " --out " + (dir / "localize").string() + " --load " +
              map + " --localize-only");
  ASSERT_EQ(localize.exit_code, 0) << localize.output;
  const nlohmann::json states = tracking(dir / "localize")["summary"]["states"];
  // The pass starts over at the recording's first frame, which does not follow the map's last
  // one: it starts from relocalization (SlamConfig::resume_max_gap_s), and nothing is lost.
  EXPECT_EQ(states.value("lost", 0), 0) << states.dump();
  EXPECT_EQ(states.value("relocalized", 0), 1) << states.dump();
  // The pass's outputs hold its own frames, not the loaded run's whose time stamps this
  // recording repeats: its trajectory evaluates against the recording's ground truth.
  EXPECT_EQ(tracking(dir / "localize")["summary"]["frames"].get<int>(), 20);
  EXPECT_EQ(tracking(dir / "localize")["frames"].size(), 20u);
  EXPECT_EQ(io::read_tum_trajectory(dir / "localize" / "trajectory.txt").size(), 20u);
  const CliResult ape = run_cli("-q eval ape " + rec + "/groundtruth.txt " +
                                (dir / "localize" / "trajectory.txt").string() + " --align se3");
  EXPECT_EQ(ape.exit_code, 0) << ape.output;
  EXPECT_EQ(read_text(map), saved);  // no --save: the file is untouched

  // Bad files: exit 1, one line naming the file; flags that cannot go together: exit 2.
  std::ofstream(dir / "bad.slam") << "not a map";
  const CliResult bad = run_cli("-q slam --dataset " + rec + " --out " + (dir / "bad").string() +
                                " --load " + (dir / "bad.slam").string());
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find((dir / "bad.slam").string()), std::string::npos) << bad.output;
  EXPECT_EQ(std::count(bad.output.begin(), bad.output.end(), '\n'), 1) << bad.output;
  EXPECT_FALSE(fs::exists(dir / "bad"));
  const CliResult missing =
      run_cli("-q slam --dataset " + rec + " --out " + (dir / "missing").string() + " --load " +
              (dir / "no.slam").string());
  EXPECT_EQ(missing.exit_code, 1) << missing.output;
  EXPECT_NE(missing.output.find("no.slam"), std::string::npos) << missing.output;
  const CliResult nowhere =
      run_cli("-q slam --dataset " + rec + " --out " + (dir / "nowhere").string() + " --save " +
              (dir / "no" / "map.slam").string());
  EXPECT_EQ(nowhere.exit_code, 1) << nowhere.output;
  EXPECT_NE(nowhere.output.find("map.slam"), std::string::npos) << nowhere.output;
  EXPECT_FALSE(fs::exists(dir / "nowhere"));  // refused before the run
  EXPECT_EQ(
      run_cli("-q slam --dataset " + rec + " --out " + (dir / "x").string() + " --localize-only")
          .exit_code,
      2);
  EXPECT_EQ(run_cli("-q slam --dataset " + rec + " --out " + (dir / "x").string() + " --load " +
                    map + " --threaded")
                .exit_code,
            2);
}

}  // namespace
}  // namespace minemap::test
