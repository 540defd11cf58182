// SLAM speed on real frames (TUM fr1_rpy, 640x480): ORB extraction alone, and the whole
// per-frame pipeline with the per-stage medians as counters. Target: median tracking
// (extraction + matching + optimization) <= 20 ms per frame. The threaded mode fed at
// 30 Hz: does local mapping keep up (queue, declined keyframes, late frames)? And the
// relocalization candidate search, brute force against the keyframe index, at 50 and 400
// keyframes.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "minemap/io/camera_config.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/slam/system.hpp"

namespace {

const std::filesystem::path kData =
    std::filesystem::path(MINEMAP_SHARED_DATA_DIR) / "tum_rgbd_freiburg1_rpy";

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

void BM_OrbExtraction(benchmark::State& state) {
  if (!std::filesystem::exists(kData)) {
    state.SkipWithError("fr1_rpy data not found");
    return;
  }
  const minemap::io::RgbdFrame frame = minemap::io::TumDataset::open(kData).load(0);
  cv::Mat gray;
  cv::cvtColor(frame.rgb, gray, cv::COLOR_BGR2GRAY);
  const minemap::slam::OrbExtractor extractor(minemap::slam::OrbConfig{});
  for (auto _ : state) benchmark::DoNotOptimize(extractor.extract(gray));
}
BENCHMARK(BM_OrbExtraction)->Unit(benchmark::kMillisecond);

void BM_SlamFirst150Frames(benchmark::State& state) {
  if (!std::filesystem::exists(kData)) {
    state.SkipWithError("fr1_rpy data not found");
    return;
  }
  const minemap::io::TumDataset dataset = minemap::io::TumDataset::open(kData);
  std::vector<minemap::io::RgbdFrame> frames;
  for (std::size_t i = 0; i < 150; ++i) frames.push_back(dataset.load(i));
  std::vector<double> extraction, frame_to_frame, local_map, tracking, mapping;
  for (auto _ : state) {
    minemap::slam::SlamConfig config = minemap::slam::tum_freiburg1_config();
    minemap::slam::SlamSystem system(minemap::io::tum_freiburg1_rig().depth_camera, config);
    for (const auto& frame : frames) {
      const minemap::slam::FrameReport r = system.process(frame);
      extraction.push_back(r.times.extraction_ms);
      frame_to_frame.push_back(r.times.frame_to_frame_ms);
      local_map.push_back(r.times.local_map_ms);
      tracking.push_back(r.total_ms - r.times.local_mapping_ms);
      if (r.new_keyframe >= 0) mapping.push_back(r.times.local_mapping_ms);
    }
  }
  state.counters["median_tracking_ms"] = median(tracking);
  state.counters["median_extraction_ms"] = median(extraction);
  state.counters["median_frame_to_frame_ms"] = median(frame_to_frame);
  state.counters["median_local_map_ms"] = median(local_map);
  state.counters["median_local_mapping_ms_per_keyframe"] = mapping.empty() ? 0.0 : median(mapping);
}
BENCHMARK(BM_SlamFirst150Frames)->Unit(benchmark::kSecond)->Iterations(1);

// The threaded mode with frames handed over at 30 Hz (the recording's own pace is 30 Hz
// too), as a live camera would: late frames and the mapping stage's figures as counters.
void BM_SlamThreaded30Hz(benchmark::State& state) {
  if (!std::filesystem::exists(kData)) {
    state.SkipWithError("fr1_rpy data not found");
    return;
  }
  using Clock = std::chrono::steady_clock;
  const minemap::io::TumDataset dataset = minemap::io::TumDataset::open(kData);
  std::vector<minemap::io::RgbdFrame> frames;
  for (std::size_t i = 0; i < 150; ++i) frames.push_back(dataset.load(i));
  std::vector<double> tracking, late;
  double lost = 0.0;
  minemap::slam::MappingStageSummary mapping;
  for (auto _ : state) {
    minemap::slam::SlamConfig config = minemap::slam::tum_freiburg1_config();
    config.threaded = true;
    minemap::slam::SlamSystem system(minemap::io::tum_freiburg1_rig().depth_camera, config);
    const auto start = Clock::now();
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const auto due = start + std::chrono::microseconds(static_cast<long>(i * 1e6 / 30.0));
      std::this_thread::sleep_until(due);
      late.push_back(std::chrono::duration<double, std::milli>(Clock::now() - due).count());
      const minemap::slam::FrameReport r = system.process(frames[i]);
      tracking.push_back(r.total_ms);
      lost += r.state == minemap::slam::TrackingState::kLost ? 1.0 : 0.0;
    }
    system.finish();
    mapping = minemap::slam::summarize_mapping_stage(system);  // one iteration
  }
  state.counters["median_tracking_ms"] = median(tracking);
  state.counters["frames_late_over_33ms"] = static_cast<double>(
      std::count_if(late.begin(), late.end(), [](double ms) { return ms > 1000.0 / 30.0; }));
  state.counters["max_late_ms"] = *std::max_element(late.begin(), late.end());
  state.counters["keyframes_mapped"] = static_cast<double>(mapping.keyframes_mapped);
  state.counters["keyframes_declined"] = static_cast<double>(mapping.keyframes_declined);
  state.counters["max_queue_length"] = static_cast<double>(mapping.max_queue_length);
  state.counters["median_mapping_ms"] = mapping.median_mapping_ms;
  state.counters["median_wait_ms"] = mapping.median_wait_ms;
  state.counters["median_new_points_ready_ms"] = mapping.median_new_points_ready_ms;
  state.counters["keyframes_not_refined"] = static_cast<double>(mapping.keyframes_not_refined);
  state.counters["adjustments_stopped_early"] =
      static_cast<double>(mapping.adjustments_stopped_early);
  state.counters["median_snapshot_ms"] = mapping.median_snapshot_ms;
  state.counters["frames_lost"] = lost;
  state.counters["frames_waited_for_mapping"] =
      static_cast<double>(mapping.frames_waited_for_mapping);
}
BENCHMARK(BM_SlamThreaded30Hz)->Unit(benchmark::kSecond)->Iterations(1);

// A map of n keyframes from fr1_rpy frames (every frame, then mirrored copies for more than
// 300), each feature with depth a map point, indexed as SLAM does; the query is a blurred
// frame of the sequence.
struct CandidateSearchSetup {
  minemap::slam::MapStore map;
  minemap::slam::KeyframeIndex index;
  minemap::slam::Frame query;
};

CandidateSearchSetup candidate_search_setup(std::size_t n) {
  using namespace minemap;
  using namespace minemap::slam;
  const minemap::io::TumDataset dataset = minemap::io::TumDataset::open(kData);
  const PinholeCamera camera = minemap::io::tum_freiburg1_rig().depth_camera;
  const OrbExtractor extractor(OrbConfig{});
  const RgbdCamera rgbd = RgbdCamera::create(camera, {}, extractor.level_scales());
  const auto frame_of = [&](const cv::Mat& bgr, const cv::Mat& depth, std::size_t index) {
    cv::Mat gray;
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
    return make_frame(index, static_cast<double>(index), extractor.extract(gray), depth, camera,
                      rgbd);
  };
  CandidateSearchSetup setup;
  const std::size_t step = std::max<std::size_t>(1, dataset.size() / n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = (k * step) % dataset.size();
    minemap::io::RgbdFrame input = dataset.load(i);
    if (k * step >= dataset.size()) {
      cv::flip(input.rgb, input.rgb, 1);
      cv::flip(input.depth_m, input.depth_m, 1);
    }
    const KeyFrameId kf = setup.map.add_keyframe(frame_of(input.rgb, input.depth_m, k), Rigid3d());
    const KeyFrame& keyframe = setup.map.keyframe(kf);
    for (std::size_t f = 0; f < keyframe.frame.size(); ++f) {
      const Feature& feature = keyframe.frame.features[f];
      if (!feature.has_depth()) continue;
      const MapPointId p =
          setup.map.add_map_point(rgbd.unproject(feature.pixel, feature.depth_m), kf);
      setup.map.add_observation(p, kf, static_cast<int>(f));
    }
    setup.index.update(setup.map);  // trains at the 20th keyframe, as in SLAM, then adds
  }
  minemap::io::RgbdFrame input = dataset.load(dataset.size() / 2 + step / 2);
  cv::GaussianBlur(input.rgb, input.rgb, cv::Size(3, 3), 0.8);
  setup.query = frame_of(input.rgb, input.depth_m, n);
  return setup;
}

// range(0): keyframes; range(1): 1 = with the index, 0 = brute force.
void BM_RelocalizationCandidates(benchmark::State& state) {
  if (!std::filesystem::exists(kData)) {
    state.SkipWithError("fr1_rpy data not found");
    return;
  }
  const CandidateSearchSetup setup =
      candidate_search_setup(static_cast<std::size_t>(state.range(0)));
  const bool indexed = state.range(1) != 0;
  if (indexed && !setup.index.trained()) {
    state.SkipWithError("index not trained");
    return;
  }
  const minemap::slam::RelocalizationConfig config;
  std::size_t candidates = 0;
  for (auto _ : state) {
    const auto found = minemap::slam::relocalization_candidates(
        setup.query, setup.map, indexed ? &setup.index : nullptr, config);
    candidates = found.size();
    benchmark::DoNotOptimize(found.data());
  }
  state.counters["keyframes"] = static_cast<double>(setup.map.keyframes().size());
  state.counters["candidates_matched"] = static_cast<double>(candidates);
  state.counters["words"] = static_cast<double>(setup.index.vocabulary().size());
}
BENCHMARK(BM_RelocalizationCandidates)
    ->Args({50, 0})
    ->Args({50, 1})
    ->Args({400, 0})
    ->Args({400, 1})
    ->Unit(benchmark::kMillisecond);

// The index query alone (bag-of-words transform and inverted-file scoring).
void BM_KeyframeIndexQuery(benchmark::State& state) {
  if (!std::filesystem::exists(kData)) {
    state.SkipWithError("fr1_rpy data not found");
    return;
  }
  const CandidateSearchSetup setup =
      candidate_search_setup(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(setup.index.query(setup.query, 20));
}
BENCHMARK(BM_KeyframeIndexQuery)->Arg(50)->Arg(400)->Arg(1000)->Unit(benchmark::kMillisecond);

// Loop detection's query for one keyframe (LoopCloser::detect: the keyframe's vector scored
// against every indexed keyframe, candidates filtered and grouped), at n keyframes. The issue's
// target: at most 10 ms per keyframe at 1,000 keyframes.
void BM_LoopDetectionQuery(benchmark::State& state) {
  if (!std::filesystem::exists(kData)) {
    state.SkipWithError("fr1_rpy data not found");
    return;
  }
  const CandidateSearchSetup setup =
      candidate_search_setup(static_cast<std::size_t>(state.range(0)));
  const minemap::slam::LoopCloser closer({}, minemap::slam::RgbdCamera{});
  const minemap::slam::KeyFrameId newest = setup.map.keyframes().rbegin()->first;
  std::size_t candidates = 0;
  for (auto _ : state) {
    const auto found = closer.detect(setup.map, setup.index, newest);
    candidates = found.size();
    benchmark::DoNotOptimize(found.data());
  }
  state.counters["keyframes"] = static_cast<double>(setup.index.size());
  state.counters["candidates"] = static_cast<double>(candidates);
}
BENCHMARK(BM_LoopDetectionQuery)->Arg(400)->Arg(1000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
