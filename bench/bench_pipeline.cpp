// `minemap run` on the 100 m clear simulated roadway (30 Hz, 640x480): the real-time
// factor (seconds of recording per second of wall time; issue target >= 1.0 with every
// frame tracked as offline) and each stage's share of the per-frame budget (33.3 ms).
// The recording is rendered once into <build>/bench-data/ and reused.
//   MINEMAP_BENCH_LENGTH_M: roadway length (default 100)

#include <benchmark/benchmark.h>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <filesystem>

#include "minemap/pipeline/run.hpp"
#include "minemap/sim/recording.hpp"

namespace {

using namespace minemap;
namespace fs = std::filesystem;

double length_m() {
  const char* v = std::getenv("MINEMAP_BENCH_LENGTH_M");
  return v ? std::atof(v) : 100.0;
}

fs::path recording() {
  const fs::path dir =
      fs::path(MINEMAP_BENCH_DATA_DIR) / ("clear-" + std::to_string(int(length_m())) + "m");
  if (!fs::exists(dir / "groundtruth.txt")) {
    fs::remove_all(dir);
    sim::RecordingConfig config;
    config.preset = "clear";
    config.roadway.length_m = length_m();
    (void)sim::write_recording(dir, config);
  }
  return dir;
}

void run(benchmark::State& state, bool realtime) {
  const fs::path dataset = recording();
  pipeline::RunConfig config;
  config.dataset = dataset;
  config.rig = io::read_rig_config(dataset / "camera.yaml");
  config.out = fs::temp_directory_path() / (realtime ? "bench-run-realtime" : "bench-run");
  config.force = true;
  config.realtime = realtime;
  config.write_report = false;
  pipeline::RunResult result;
  for (auto _ : state) result = pipeline::run_recording(config);
  const nlohmann::json& s = result.summary;
  state.counters["real_time_factor"] = s["real_time_factor"].get<double>();
  state.counters["frames"] = static_cast<double>(result.frames);
  state.counters["tracked"] = static_cast<double>(result.tracked);
  state.counters["dropped"] = static_cast<double>(result.dropped);
  state.counters["ape_m"] = s["evaluation"]["ape_se3_m"]["rmse"].get<double>();
  for (const auto& [stage, t] : s["timings"].items()) {
    if (t.contains("median_ms")) {
      state.counters[stage + " median_ms"] = t["median_ms"].get<double>();
      state.counters[stage + " p95_ms"] = t["p95_ms"].get<double>();
    }
    state.counters[stage + " total_s"] = t["total_s"].get<double>();
  }
}

void BM_RunOffline(benchmark::State& state) { run(state, false); }
void BM_RunRealtime(benchmark::State& state) { run(state, true); }

BENCHMARK(BM_RunOffline)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_RunRealtime)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
