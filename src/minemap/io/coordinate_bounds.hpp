#pragma once
// The largest coordinate a reader accepts: a point or position beyond a million kilometres is
// a corrupt value, and one that large would overflow the squares of an error or a distance.

#include <cmath>
#include <cstdio>
#include <string>

#include "minemap/core/error.hpp"

namespace minemap::io {

inline constexpr double kMaxCoordinateM = 1e9;

[[nodiscard]] inline bool usable_coordinate(double value) {
  return std::isfinite(value) && std::abs(value) <= kMaxCoordinateM;
}

// "<location>: <name> <value> is not finite | is beyond ..."; location names the file and the
// line or record ("a.txt:3", "b.ply: vertex 7").
[[nodiscard]] inline InputError coordinate_error(double value, const std::string& location,
                                                 const char* name) {
  char text[64];
  std::snprintf(text, sizeof text, "%g", value);
  return InputError(location + ": " + name + " " + text +
                    (std::isfinite(value) ? " is beyond +-1e9 m (corrupt?)" : " is not finite"));
}

}  // namespace minemap::io
