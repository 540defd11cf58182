// `minemap bench occupancy`: the occupancy map side by side with liboctomap on identical
// input in one run (issue benchmarks 1-3).

#include <tbb/global_control.h>

#include <iostream>
#include <memory>
#include <optional>

#include "cli_support.hpp"
#include "commands.hpp"
#include "minemap/occupancy/benchmark.hpp"

namespace minemap::app {

namespace {

struct OccupancyBenchOptions {
  bool json = false;
  bool quick = false;
  int threads = 0;
  int repetitions = 5;
};

void run_occupancy_bench(const OccupancyBenchOptions& o) {
  occupancy::OctomapComparisonConfig config;
  config.repetitions = o.repetitions;
  if (o.quick) {  // a smoke test: a 160x120 frame, 1 m of roadway
    config.width = 160;
    config.height = 120;
    config.agreement_length_m = config.memory_length_m = 1.0;
  }
  std::optional<tbb::global_control> limit;
  if (o.threads > 0) {
    limit.emplace(tbb::global_control::max_allowed_parallelism,
                  static_cast<std::size_t>(o.threads));
  }
  const occupancy::OctomapComparison c = occupancy::compare_with_octomap(config);
  if (o.json) {
    print_json(occupancy::to_json(c));
    return;
  }
  std::cout << "benchmark 1: " << config.width << "x" << config.height << " depth frame, " << c.rays
            << " rays: ours " << c.ours_s * 1e3 << " ms (" << c.threads << " threads), "
            << c.ours_single_thread_s * 1e3 << " ms (1 thread); OctoMap " << c.octomap_s * 1e3
            << " ms; speedup " << c.octomap_s / c.ours_s << "x\n"
            << "benchmark 2: OctoMap discretize=true " << c.octomap_discretize_s * 1e3
            << " ms; downsampled (" << c.downsampled_rays << " rays) ours "
            << c.ours_downsampled_s * 1e3 << " ms, OctoMap " << c.octomap_downsampled_s * 1e3
            << " ms\n"
            << "benchmark 3 (" << c.sizes.frames << " frames): memory ours " << c.sizes.ours_bytes
            << " B, OctoMap " << c.sizes.octomap_bytes << " B; files .mmap "
            << c.sizes.ours_file_bytes << " B (max-likelihood " << c.sizes.ours_ml_file_bytes
            << " B), .ot " << c.sizes.ot_file_bytes << " B, .bt " << c.sizes.bt_file_bytes << " B\n"
            << "agreement: " << c.agreement.fraction * 100.0 << " % of " << c.agreement.voxels
            << " voxels\n";
}

}  // namespace

void add_bench_command(CLI::App& root, Action& action) {
  CLI::App* bench = root.add_subcommand("bench", "Benchmarks against reference libraries");
  bench->require_subcommand(1);
  auto o = std::make_shared<OccupancyBenchOptions>();
  CLI::App* s = bench->add_subcommand(
      "occupancy", "The occupancy map against liboctomap's insertPointCloud, in one run");
  s->add_flag("--json", o->json, "Print the figures as one JSON object");
  s->add_flag("--quick", o->quick, "A 160x120 frame and 1 m of roadway (a smoke test)");
  s->add_option("--threads", o->threads, "TBB threads for our map (default: every core)")
      ->check(CLI::PositiveNumber);
  s->add_option("--repetitions", o->repetitions, "Times are medians of this many runs")
      ->check(CLI::Range(1, 1000));
  s->callback([o, &action] { action = [o] { run_occupancy_bench(*o); }; });
}

}  // namespace minemap::app
