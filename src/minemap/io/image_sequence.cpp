#include "minemap/io/image_sequence.hpp"

#include <algorithm>
#include <string>
#include <utility>

#include "minemap/core/error.hpp"
#include "minemap/io/text_lines.hpp"

namespace minemap::io {

namespace fs = std::filesystem;

namespace {

std::vector<fs::path> images_by_name(const fs::path& folder) {
  if (!fs::is_directory(folder)) throw InputError(at_file(folder, "image folder not found"));
  std::vector<fs::path> images;
  for (const fs::directory_entry& e : fs::directory_iterator(folder)) {
    const std::string ext = e.path().extension().string();
    if (e.is_regular_file() &&
        (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".pgm")) {
      images.push_back(e.path());
    }
  }
  std::sort(images.begin(), images.end());
  if (images.empty()) throw InputError(at_file(folder, "no images (.png, .jpg, .bmp, .pgm) found"));
  return images;
}

std::vector<double> times_from_list(const fs::path& file, std::size_t images,
                                    const fs::path& folder) {
  std::string storage;
  std::vector<double> times;
  for (const TextLine& line : read_text_lines(file, storage)) {
    const double t = parse_double(line.fields[0], file, line.number, "time stamp");
    if (!times.empty() && t <= times.back()) {
      throw InputError(
          at_line(file, line.number,
                  "time stamp " + std::string(line.fields[0]) + " is not after the previous one"));
    }
    times.push_back(t);
  }
  if (times.size() != images) {
    throw InputError(at_file(file, std::to_string(times.size()) + " time stamps, but " +
                                       folder.string() + " has " + std::to_string(images) +
                                       " images"));
  }
  return times;
}

// Every stem a time stamp: the images sorted by time. Some but not all: refused, since either
// reading would give some images a wrong time.
bool order_by_name_times(std::vector<fs::path>& images, std::vector<double>& times) {
  const auto timed = std::count_if(images.begin(), images.end(), [](const fs::path& p) {
    return is_time_stamp_name(p.stem().string());
  });
  if (timed == 0) return false;
  if (static_cast<std::size_t>(timed) != images.size()) {
    const auto odd = std::find_if(images.begin(), images.end(), [](const fs::path& p) {
      return !is_time_stamp_name(p.stem().string());
    });
    throw InputError(at_file(*odd, "name is not a time stamp like the other " +
                                       std::to_string(timed) + " (give a time list)"));
  }
  std::vector<std::pair<double, fs::path>> by_time;
  for (const fs::path& p : images) by_time.emplace_back(std::stod(p.stem().string()), p);
  std::sort(by_time.begin(), by_time.end());
  images.clear();
  times.clear();
  for (const auto& [t, p] : by_time) {
    if (!times.empty() && t == times.back()) {
      throw InputError(at_file(p, "has the same time stamp as " + images.back().string()));
    }
    times.push_back(t);
    images.push_back(p);
  }
  return true;
}

}  // namespace

bool is_time_stamp_name(const std::string& stem) {
  const std::size_t point = stem.find('.');
  if (point == std::string::npos || point == 0 || point + 1 == stem.size()) return false;
  const auto digits = [&](std::size_t from, std::size_t to) {
    return std::all_of(stem.begin() + static_cast<long>(from), stem.begin() + static_cast<long>(to),
                       [](char c) { return c >= '0' && c <= '9'; });
  };
  return digits(0, point) && digits(point + 1, stem.size());
}

ImageSequence read_image_sequence(const fs::path& folder, double fps, const fs::path& times_file) {
  ImageSequence sequence;
  sequence.images = images_by_name(folder);
  if (!times_file.empty()) {
    sequence.timestamps_s = times_from_list(times_file, sequence.images.size(), folder);
    return sequence;
  }
  sequence.timed_by_names = order_by_name_times(sequence.images, sequence.timestamps_s);
  if (!sequence.timed_by_names) {
    if (!(fps > 0.0)) throw InputError("frame rate " + std::to_string(fps) + ": must be positive");
    for (std::size_t i = 0; i < sequence.images.size(); ++i) {
      sequence.timestamps_s.push_back(static_cast<double>(i) / fps);
    }
  }
  return sequence;
}

}  // namespace minemap::io
