#include "minemap/depth/depth_stream.hpp"

#include <tbb/parallel_pipeline.h>

#include <algorithm>
#include <string>

#include "minemap/core/error.hpp"

namespace minemap::depth {

namespace {

// The chain split around its temporal stages: [begin, first temporal), [first, last temporal],
// (last temporal, end). Without temporal stages everything is "before".
struct ChainParts {
  std::vector<FilterStage> before, temporal, after;
};

ChainParts split(const std::vector<FilterStage>& stages) {
  const auto is_temporal = [](const FilterStage& s) {
    return std::holds_alternative<TemporalConfig>(s);
  };
  const auto first = std::find_if(stages.begin(), stages.end(), is_temporal);
  if (first == stages.end()) return {stages, {}, {}};
  const auto last = std::find_if(stages.rbegin(), stages.rend(), is_temporal).base();
  return {{stages.begin(), first}, {first, last}, {last, stages.end()}};
}

// One frame on its way through the pipeline.
struct Token {
  std::size_t index = 0;
  StereoInput input;
  DepthStreamResult result;
};

}  // namespace

DepthStream::DepthStream(const io::StereoPair& pair, DepthStreamConfig config)
    : config_(std::move(config)), temporal_(split(config_.filters).temporal) {
  if (config_.frames_in_flight < 1 || config_.frames_in_flight > 16) {
    throw InputError("depth stream: frames_in_flight " + std::to_string(config_.frames_in_flight) +
                     " must be 1 to 16");
  }
  const ChainParts parts = split(config_.filters);
  for (int i = 0; i < config_.frames_in_flight; ++i) {
    slots_.push_back(std::make_unique<Slot>(Slot{StereoDepth(pair, config_.stereo),
                                                 DepthFilterChain(parts.before),
                                                 DepthFilterChain(parts.after)}));
  }
}

const PinholeCamera& DepthStream::depth_camera() const {
  return slots_.front()->stereo.depth_camera();
}

double DepthStream::baseline_m() const { return slots_.front()->stereo.baseline_m(); }

void DepthStream::run(const Source& source, const Sink& sink) {
  const std::size_t slots = slots_.size();
  // At most `slots` frames are in flight and they leave in order, so frame i's slot and token,
  // i % slots, were released by frame i - slots before frame i enters.
  std::vector<Token> tokens(slots);
  std::size_t next_index = 0;
  const auto read = [&](tbb::flow_control& control) -> std::size_t {
    std::optional<StereoInput> input = source();
    if (!input) {
      control.stop();
      return 0;
    }
    Token& token = tokens[next_index % slots];
    token.index = next_index;
    token.input = std::move(*input);
    return next_index++;
  };
  const auto match = [&](std::size_t index) -> std::size_t {
    Token& token = tokens[index % slots];
    Slot& slot = *slots_[index % slots];
    token.result.index = index;
    token.result.stereo = slot.stereo.compute(token.input.left, token.input.right);
    token.input = {};
    token.result.filtered_m = slot.before_temporal.stages().empty()
                                  ? token.result.stereo.depth_m
                                  : slot.before_temporal.apply(token.result.stereo.depth_m);
    return index;
  };
  const auto temporal = [&](std::size_t index) -> std::size_t {
    cv::Mat& depth = tokens[index % slots].result.filtered_m;
    if (!temporal_.stages().empty()) depth = temporal_.apply(depth);
    return index;
  };
  const auto finish = [&](std::size_t index) -> std::size_t {
    DepthFilterChain& after = slots_[index % slots]->after_temporal;
    cv::Mat& depth = tokens[index % slots].result.filtered_m;
    if (!after.stages().empty()) depth = after.apply(depth);
    return index;
  };
  const auto deliver = [&](std::size_t index) {
    DepthStreamResult result = std::move(tokens[index % slots].result);
    tokens[index % slots].result = {};
    sink(std::move(result));
  };
  tbb::parallel_pipeline(
      slots,
      tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order, read) &
          tbb::make_filter<std::size_t, std::size_t>(tbb::filter_mode::parallel, match) &
          tbb::make_filter<std::size_t, std::size_t>(tbb::filter_mode::serial_in_order, temporal) &
          tbb::make_filter<std::size_t, std::size_t>(tbb::filter_mode::parallel, finish) &
          tbb::make_filter<std::size_t, void>(tbb::filter_mode::serial_in_order, deliver));
}

}  // namespace minemap::depth
