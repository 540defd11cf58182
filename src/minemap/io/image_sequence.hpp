#pragma once
// A folder of images as a recording: the images in time order and the time of each. A file
// is named by its time only when its stem is seconds with a decimal point (TUM's
// "1305031102.175304.png"); a frame number such as minemap sim's "000007.png" is not a time.

#include <filesystem>
#include <string>
#include <vector>

namespace minemap::io {

struct ImageSequence {
  std::vector<std::filesystem::path> images;  // in time order
  std::vector<double> timestamps_s;           // one per image, increasing
  bool timed_by_names = false;                // else by a time list or index / fps
};

// True for "1305031102.175304" (digits, a point, digits), false for "000007" or "left_3".
[[nodiscard]] bool is_time_stamp_name(const std::string& stem);

// The .png/.jpg/.jpeg/.bmp/.pgm files of `folder`. Times: from `times_file` when given (one
// time stamp in seconds first on each line, '#' comments, as many as images, increasing; the
// images in name order); else from the names when every stem is a time stamp (images in time
// order); else index / fps (images in name order). Throws InputError naming the folder or
// file:line: no images, a time list of the wrong length or not increasing, names of which
// some are time stamps and some not, or two names for one time.
[[nodiscard]] ImageSequence read_image_sequence(const std::filesystem::path& folder, double fps,
                                                const std::filesystem::path& times_file = {});

}  // namespace minemap::io
