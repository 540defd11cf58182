#include "minemap/io/trajectory_io.hpp"

#include <cmath>
#include <cstdio>
#include <string>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/coordinate_bounds.hpp"
#include "minemap/io/text_lines.hpp"

namespace minemap::io {

namespace {
constexpr double kQuaternionNormTolerance = 1e-2;
}

Trajectory read_tum_trajectory(const std::filesystem::path& file) {
  std::string storage;
  const std::vector<TextLine> lines = read_text_lines(file, storage);
  Trajectory trajectory;
  trajectory.reserve(lines.size());
  for (const TextLine& line : lines) {
    if (line.fields.size() != 8) {
      throw InputError(at_line(file, line.number,
                               "expected 8 fields 'timestamp tx ty tz qx qy qz qw', got " +
                                   std::to_string(line.fields.size())));
    }
    double v[8];
    static constexpr const char* kNames[8] = {"timestamp", "tx", "ty", "tz",
                                              "qx",        "qy", "qz", "qw"};
    for (int i = 0; i < 8; ++i) v[i] = parse_double(line.fields[i], file, line.number, kNames[i]);
    for (int i = 1; i <= 3; ++i) {
      if (!usable_coordinate(v[i])) {
        throw coordinate_error(v[i], file.string() + ":" + std::to_string(line.number), kNames[i]);
      }
    }
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > kQuaternionNormTolerance) {
      throw InputError(
          at_line(file, line.number, "quaternion norm " + std::to_string(q.norm()) + " is not 1"));
    }
    if (!trajectory.empty() && v[0] <= trajectory.back().timestamp_s) {
      throw InputError(
          at_line(file, line.number,
                  "timestamp " + std::string(line.fields[0]) + " is not after the previous one"));
    }
    trajectory.push_back({v[0], Rigid3d(q, Eigen::Vector3d(v[1], v[2], v[3]))});
  }
  return trajectory;
}

void write_tum_trajectory(const std::filesystem::path& file, const Trajectory& trajectory) {
  write_atomically(file, [&](std::ostream& out) {
    out << "# timestamp tx ty tz qx qy qz qw\n";
    char buffer[256];
    for (const StampedPose& pose : trajectory) {
      const Eigen::Vector3d& t = pose.world_from_camera.translation();
      const Eigen::Quaterniond& q = pose.world_from_camera.rotation();
      std::snprintf(buffer, sizeof buffer, "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n",
                    pose.timestamp_s, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
      out << buffer;
    }
  });
}

}  // namespace minemap::io
