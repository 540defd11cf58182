// Stereo 640x400 to filtered depth, stage by stage (issue target: >= 30 frames/s for the
// whole pipeline on the 2-core machine). Every benchmark reports wall time and the process
// CPU time of all threads: on a loaded machine the wall time grows, the CPU time much less.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "minemap/depth/depth_stream.hpp"
#include "minemap/depth/filters.hpp"
#include "minemap/depth/stereo_depth.hpp"
#include "minemap/sim/recording.hpp"
#include "minemap/sim/render.hpp"
#include "minemap/sim/rig.hpp"
#include "minemap/sim/roadway.hpp"

namespace {

using namespace minemap;

constexpr int kWidth = 640, kHeight = 400;

// Milliseconds, wall and process CPU time, and with --benchmark_repetitions the minimum: the
// figure least disturbed by other work on a shared machine.
void timed(benchmark::internal::Benchmark* b) {
  b->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
  b->ComputeStatistics(
      "min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); });
}

// A textured slanted plane: disparity from 20 px (top) to 60 px (bottom).
struct Pair {
  cv::Mat left, right;
};

Pair textured_pair() {
  cv::RNG rng(5);
  cv::Mat texture(kHeight, kWidth + 128, CV_8UC1);
  rng.fill(texture, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(texture, texture, cv::Size(0, 0), 1.2);
  Pair p{cv::Mat(kHeight, kWidth, CV_8UC1), cv::Mat(kHeight, kWidth, CV_8UC1)};
  for (int y = 0; y < kHeight; ++y) {
    const int d = 20 + 40 * y / kHeight;
    for (int x = 0; x < kWidth; ++x) {
      p.left.at<uchar>(y, x) = texture.at<uchar>(y, x + 64);
      p.right.at<uchar>(y, x) = texture.at<uchar>(y, std::min(x + 64 + d, kWidth + 127));
    }
  }
  return p;
}

io::StereoPair oak_like_pair() {
  PinholeCamera c;
  c.width = kWidth;
  c.height = kHeight;
  c.fx = c.fy = 450.0;
  c.cx = 319.5;
  c.cy = 199.5;
  c.distortion = {-0.05, 0.01, 0.0, 0.0, 0.0};
  return {c, c, Rigid3d(Eigen::Quaterniond::Identity(), {-0.075, 0.0, 0.0})};
}

void BM_Rectify(benchmark::State& state) {
  const calib::StereoRectification r = calib::rectify_stereo(oak_like_pair());
  const Pair p = textured_pair();
  for (auto _ : state) {
    benchmark::DoNotOptimize(r.rectify_left(p.left).data);
    benchmark::DoNotOptimize(r.rectify_right(p.right).data);
  }
}
BENCHMARK(BM_Rectify)->Apply(timed);

// Arguments: left-right check (0: none, else the right view's downscale: 2 default, 1 full
// resolution), subpixel levels, extended disparity, own SGM (1) or OpenCV's SGBM (0).
void BM_Disparity(benchmark::State& state) {
  depth::StereoMatcherConfig config;
  config.left_right_check = state.range(0) != 0;
  config.left_right_downscale = std::max(1, static_cast<int>(state.range(0)));
  config.subpixel_levels = static_cast<int>(state.range(1));
  config.extended_disparity = state.range(2) != 0;
  config.own_sgm = state.range(3) != 0;
  depth::StereoMatcher matcher(config);
  const Pair p = textured_pair();
  for (auto _ : state) benchmark::DoNotOptimize(matcher.disparity(p.left, p.right).data);
}
BENCHMARK(BM_Disparity)
    ->ArgNames({"lr_downscale", "subpixel", "extended", "own_sgm"})
    ->Args({0, 16, 0, 0})
    ->Args({0, 32, 0, 0})
    ->Args({2, 16, 0, 0})
    ->Args({2, 32, 0, 0})
    ->Args({1, 32, 0, 0})
    ->Args({2, 32, 1, 0})
    ->Args({0, 16, 0, 1})
    ->Args({0, 32, 0, 1})
    ->Args({2, 32, 0, 1})
    ->Args({2, 32, 1, 1})
    ->Apply(timed);

cv::Mat pipeline_depth() {
  depth::StereoDepth stereo(oak_like_pair(), {});
  const Pair p = textured_pair();
  return stereo.compute(p.left, p.right).depth_m;
}

void BM_Filter(benchmark::State& state) {
  const cv::Mat depth_m = pipeline_depth();
  const depth::FilterStage stage =
      depth::default_chain().at(static_cast<std::size_t>(state.range(0)));
  state.SetLabel(depth::stage_name(stage));
  depth::DepthFilterChain chain({stage});
  for (auto _ : state) benchmark::DoNotOptimize(chain.apply(depth_m).data);
}
BENCHMARK(BM_Filter)->DenseRange(0, 4)->Apply(timed);

// A depth frame of the clear simulated roadway as `minemap sim` renders it (640x480, with the
// sensor's scattered dropouts: nearly every pixel has a hole in its median window).
cv::Mat roadway_depth() {
  sim::RoadwayConfig config;
  config.length_m = 30.0;
  const sim::Roadway roadway = sim::generate_roadway(config);
  const Trajectory poses = sim::rig_trajectory(roadway.route_xy, false, {});
  const sim::Renderer renderer(sim::oak_rgb_camera(), {});
  return renderer.render(roadway.world, poses.at(90).world_from_camera, 90).depth_m;
}

void BM_FilterRoadway(benchmark::State& state) {
  const cv::Mat depth_m = roadway_depth();
  const depth::FilterStage stage =
      depth::default_chain().at(static_cast<std::size_t>(state.range(0)));
  state.SetLabel(depth::stage_name(stage));
  depth::DepthFilterChain chain({stage});
  for (auto _ : state) benchmark::DoNotOptimize(chain.apply(depth_m).data);
  state.counters["valid"] =
      static_cast<double>(cv::countNonZero(depth_m > 0.0f)) / static_cast<double>(depth_m.total());
}
BENCHMARK(BM_FilterRoadway)->DenseRange(0, 4)->Apply(timed);

void BM_FilterChainRoadway(benchmark::State& state) {
  const cv::Mat depth_m = roadway_depth();
  depth::DepthFilterChain chain(depth::default_chain());
  for (auto _ : state) benchmark::DoNotOptimize(chain.apply(depth_m).data);
}
BENCHMARK(BM_FilterChainRoadway)->Apply(timed);

void BM_FilterChain(benchmark::State& state) {
  const cv::Mat depth_m = pipeline_depth();
  depth::DepthFilterChain chain(depth::default_chain());
  for (auto _ : state) benchmark::DoNotOptimize(chain.apply(depth_m).data);
}
BENCHMARK(BM_FilterChain)->Apply(timed);

void BM_StereoToFilteredDepth(benchmark::State& state) {
  depth::StereoDepth stereo(oak_like_pair(), {});
  depth::DepthFilterChain chain(depth::default_chain());
  const Pair p = textured_pair();
  for (auto _ : state)
    benchmark::DoNotOptimize(chain.apply(stereo.compute(p.left, p.right).depth_m).data);
  state.SetItemsProcessed(state.iterations());  // frames
}
// One frame at a time: the latency of a frame. Process CPU time (all threads): the work per
// frame.
BENCHMARK(BM_StereoToFilteredDepth)->Apply(timed);

// Throughput on a stream: DepthStream with frames_in_flight frames at once (the argument; 1 is
// the one-frame-at-a-time pipeline). An iteration is a frame, so the time column is per frame
// (1000 / fps); latency_ms is the mean time from reading a frame to its result.
void BM_DepthStream(benchmark::State& state) {
  constexpr int kFrames = 16;
  depth::DepthStreamConfig config;
  config.frames_in_flight = static_cast<int>(state.range(0));
  depth::DepthStream stream(oak_like_pair(), config);
  const Pair p = textured_pair();
  using Clock = std::chrono::steady_clock;
  std::vector<Clock::time_point> started(kFrames);
  double latency_s = 0.0;
  std::size_t frames = 0;
  while (state.KeepRunningBatch(kFrames)) {
    int read = 0;
    stream.run(
        [&]() -> std::optional<depth::StereoInput> {
          if (read == kFrames) return std::nullopt;
          started[static_cast<std::size_t>(read++)] = Clock::now();
          return depth::StereoInput{p.left, p.right};
        },
        [&](depth::DepthStreamResult result) {
          benchmark::DoNotOptimize(result.filtered_m.data);
          latency_s += std::chrono::duration<double>(Clock::now() - started[result.index]).count();
          ++frames;
        });
  }
  state.counters["latency_ms"] =
      1e3 * latency_s / static_cast<double>(std::max<std::size_t>(frames, 1));
  state.SetItemsProcessed(state.iterations());  // frames
}
BENCHMARK(BM_DepthStream)->ArgName("in_flight")->Arg(1)->Arg(2)->Apply(timed);

}  // namespace

BENCHMARK_MAIN();
