// Rendering speed of the simulator: one 640x480 RGB-D frame (ray casting,
// shading, sensor model, a fresh output frame) on roadways of growing length;
// the target is >= 30 frames/s on the 2-core machine, independent of the
// roadway's length. "Time" is wall time per frame; "CPU" the CPU time of all
// threads per frame (the steadier figure on a loaded machine).

#include <benchmark/benchmark.h>

#include "minemap/sim/render.hpp"
#include "minemap/sim/rig.hpp"
#include "minemap/sim/roadway.hpp"

namespace {

using namespace minemap;

void BM_RenderRgbd(benchmark::State& state) {
  sim::RoadwayConfig config;
  config.length_m = static_cast<double>(state.range(0));
  const sim::Roadway roadway = sim::generate_roadway(config);
  const Trajectory trajectory = sim::rig_trajectory(roadway.route_xy, false, {});
  sim::RenderConfig render;
  render.lighting = static_cast<sim::Lighting>(state.range(1));
  render.dust_density = state.range(1) == 1 ? 0.3 : 0.0;
  const sim::Renderer renderer(sim::oak_rgb_camera(), render);
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = (i * 97) % trajectory.size();
    benchmark::DoNotOptimize(renderer.render(roadway.world, trajectory[k].world_from_camera, k));
    ++i;
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderRgbd)
    ->ArgsProduct({{100, 2000}, {0, 1}})
    ->ArgNames({"length_m", "lighting"})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

void BM_GenerateRoadway(benchmark::State& state) {
  sim::RoadwayConfig config;
  config.length_m = static_cast<double>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(sim::generate_roadway(config));
}
BENCHMARK(BM_GenerateRoadway)->Arg(100)->Arg(2000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
