// `minemap bench occupancy` end to end: the figures the issue asks for, on a small frame.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "support/cli.hpp"

namespace minemap::test {
namespace {

TEST(BenchCli, OccupancyJsonHasTheComparisonFigures) {
  const CliResult r = run_cli("bench occupancy --quick --repetitions 1 --threads 2 --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // liboctomap writes progress to stderr, which run_cli merges: the object is what is
  // between the first { and the last }.
  const std::size_t begin = r.output.find('{'), end = r.output.rfind('}');
  ASSERT_NE(begin, std::string::npos) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output.substr(begin, end - begin + 1));
  for (const char* key : {"speedup", "agreement", "ours_bytes", "octomap_bytes", "ours_ms",
                          "octomap_ms", "threads", "discretize", "downsampled", "rays"}) {
    EXPECT_TRUE(j.contains(key)) << key << " in " << r.output;
  }
  EXPECT_EQ(j["rays"].get<int>(), 160 * 120);  // every pixel of the roadway has a return
  EXPECT_EQ(j["threads"].get<int>(), 2);
  EXPECT_GE(j["agreement"].get<double>(), 0.999);
  EXPECT_GT(j["agreement_voxels"].get<double>(), 10'000);
  EXPECT_GT(j["ours_bytes"].get<double>(), 0);
  EXPECT_GT(j["octomap_bytes"].get<double>(), 0);
  EXPECT_GT(j["speedup"].get<double>(), 0.0);  // speed targets live in the benchmarks
  EXPECT_NEAR(j["speedup"].get<double>(),
              j["octomap_ms"].get<double>() / j["ours_ms"].get<double>(), 1e-9);
  EXPECT_LT(j["downsampled"]["rays"].get<int>(), 160 * 120);
}

TEST(BenchCli, BadOptionsAreUsageErrors) {
  EXPECT_EQ(run_cli("bench").exit_code, 2);
  EXPECT_EQ(run_cli("bench occupancy --threads 0").exit_code, 2);
  EXPECT_EQ(run_cli("bench occupancy --repetitions x").exit_code, 2);
}

}  // namespace
}  // namespace minemap::test
