// SLAM speed on real frames (TUM fr1_rpy, 640x480): ORB extraction alone, and the whole
// per-frame pipeline with the per-stage medians as counters. Target: median tracking
// (extraction + matching + optimization) <= 20 ms per frame.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <filesystem>
#include <opencv2/imgproc.hpp>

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
    minemap::slam::SlamConfig config;
    config.rgbd.stereo_weight = minemap::slam::kTumStereoWeight;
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

}  // namespace

BENCHMARK_MAIN();
