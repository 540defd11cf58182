#include "minemap/io/tum_dataset.hpp"

#include <algorithm>
#include <cmath>

#include "minemap/core/error.hpp"
#include "minemap/io/image_io.hpp"
#include "minemap/io/text_lines.hpp"
#include "minemap/io/trajectory_io.hpp"

namespace minemap::io {

namespace fs = std::filesystem;

std::vector<TumListEntry> read_tum_list(const fs::path& file) {
  std::string storage;
  const std::vector<TextLine> lines = read_text_lines(file, storage);
  std::vector<TumListEntry> entries;
  entries.reserve(lines.size());
  for (const TextLine& line : lines) {
    if (line.fields.size() != 2) {
      throw InputError(at_line(
          file, line.number,
          "expected 2 fields 'timestamp filename', got " + std::to_string(line.fields.size())));
    }
    const double t = parse_double(line.fields[0], file, line.number, "timestamp");
    if (!entries.empty() && t <= entries.back().timestamp_s) {
      throw InputError(
          at_line(file, line.number,
                  "timestamp " + std::string(line.fields[0]) + " is not after the previous one"));
    }
    entries.push_back({t, std::string(line.fields[1])});
  }
  return entries;
}

std::vector<Association> associate(const std::vector<TumListEntry>& rgb,
                                   const std::vector<TumListEntry>& depth,
                                   double max_difference_s) {
  struct Candidate {
    double difference;
    std::size_t rgb, depth;
  };
  std::vector<Candidate> candidates;
  for (std::size_t i = 0; i < rgb.size(); ++i) {
    const double t = rgb[i].timestamp_s;
    auto it = std::lower_bound(depth.begin(), depth.end(), t - max_difference_s,
                               [](const TumListEntry& e, double v) { return e.timestamp_s < v; });
    for (; it != depth.end() && it->timestamp_s < t + max_difference_s; ++it) {
      const double difference = std::abs(it->timestamp_s - t);
      if (difference < max_difference_s) {
        candidates.push_back({difference, i, static_cast<std::size_t>(it - depth.begin())});
      }
    }
  }
  std::stable_sort(
      candidates.begin(), candidates.end(),
      [](const Candidate& a, const Candidate& b) { return a.difference < b.difference; });
  std::vector<bool> rgb_used(rgb.size(), false), depth_used(depth.size(), false);
  std::vector<Association> matches;
  for (const Candidate& c : candidates) {
    if (rgb_used[c.rgb] || depth_used[c.depth]) continue;
    rgb_used[c.rgb] = depth_used[c.depth] = true;
    matches.push_back({c.rgb, c.depth});
  }
  std::sort(matches.begin(), matches.end(),
            [](const Association& a, const Association& b) { return a.rgb_index < b.rgb_index; });
  return matches;
}

TumDataset TumDataset::open(const fs::path& folder, TumDatasetConfig config) {
  if (!fs::is_directory(folder)) throw InputError(at_file(folder, "dataset folder not found"));
  const std::vector<TumListEntry> rgb = read_tum_list(folder / "rgb.txt");
  const std::vector<TumListEntry> depth = read_tum_list(folder / "depth.txt");
  TumDataset dataset;
  dataset.folder_ = folder;
  dataset.config_ = config;
  for (const Association& a : associate(rgb, depth, config.max_difference_s)) {
    dataset.frames_.push_back({rgb[a.rgb_index].timestamp_s, depth[a.depth_index].timestamp_s,
                               rgb[a.rgb_index].relative_path, depth[a.depth_index].relative_path});
  }
  if (dataset.frames_.empty()) {
    throw InputError(at_file(folder, "empty sequence: no RGB and depth images associate within " +
                                         std::to_string(config.max_difference_s) + " s"));
  }
  if (fs::exists(folder / "groundtruth.txt")) {
    dataset.groundtruth_ = read_tum_trajectory(folder / "groundtruth.txt");
  }
  return dataset;
}

fs::path TumDataset::rgb_path(std::size_t index) const {
  return folder_ / frames_.at(index).rgb_relative;
}

fs::path TumDataset::depth_path(std::size_t index) const {
  return folder_ / frames_.at(index).depth_relative;
}

RgbdFrame TumDataset::load(std::size_t index) const {
  RgbdFrame frame;
  frame.timestamp_s = frames_.at(index).rgb_timestamp_s;
  frame.depth_timestamp_s = frames_.at(index).depth_timestamp_s;
  frame.rgb = read_color_image(rgb_path(index));
  frame.depth_m = read_depth_png(depth_path(index), config_.depth_scale);
  if (frame.rgb.size() != frame.depth_m.size()) {
    throw InputError(
        at_file(depth_path(index), "depth image is " + std::to_string(frame.depth_m.cols) + "x" +
                                       std::to_string(frame.depth_m.rows) +
                                       " but its RGB image is " + std::to_string(frame.rgb.cols) +
                                       "x" + std::to_string(frame.rgb.rows)));
  }
  return frame;
}

}  // namespace minemap::io
