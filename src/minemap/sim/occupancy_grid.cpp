#include "minemap/sim/occupancy_grid.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"

namespace minemap::sim {

namespace {
constexpr const char* kMagic = "minemap-occupancy 1";
}

std::optional<VoxelState> OccupancyGrid::state_at(const Eigen::Vector3d& point) const {
  const Eigen::Vector3d u = (point - origin_m) / resolution_m;
  const Eigen::Vector3i i(static_cast<int>(std::floor(u.x())), static_cast<int>(std::floor(u.y())),
                          static_cast<int>(std::floor(u.z())));
  if ((i.array() < 0).any() || (i.array() >= size.array()).any()) return std::nullopt;
  return states[index(i.x(), i.y(), i.z())];
}

OccupancyGrid ground_truth_occupancy(const World& world, double resolution_m,
                                     std::size_t max_voxels) {
  if (!(resolution_m >= 0.01 && resolution_m <= 2.0)) {
    throw InputError("sim: occupancy resolution " + std::to_string(resolution_m) +
                     " m outside [0.01, 2]");
  }
  OccupancyGrid grid;
  grid.resolution_m = resolution_m;
  grid.origin_m = world.bounds_min() - Eigen::Vector3d::Constant(resolution_m);
  const Eigen::Vector3d extent = world.bounds_max() - grid.origin_m;
  double count = 1.0;
  for (int k = 0; k < 3; ++k) {
    grid.size[k] = static_cast<int>(std::ceil(extent[k] / resolution_m)) + 1;
    count *= grid.size[k];
  }
  if (count > static_cast<double>(max_voxels)) {
    throw InputError("sim: occupancy at " + std::to_string(resolution_m) + " m needs " +
                     std::to_string(static_cast<long long>(count)) + " voxels (limit " +
                     std::to_string(max_voxels) + "); use a coarser resolution");
  }
  grid.states.resize(static_cast<std::size_t>(count));
  const double half_extent = 0.5 * std::sqrt(3.0) * resolution_m;
  const int rows = grid.size.y() * grid.size.z();
  tbb::parallel_for(tbb::blocked_range<int>(0, rows), [&](const tbb::blocked_range<int>& range) {
    for (int row = range.begin(); row < range.end(); ++row) {
      const int y = row % grid.size.y(), z = row / grid.size.y();
      for (int x = 0; x < grid.size.x(); ++x) {
        grid.states[grid.index(x, y, z)] = world.classify(grid.center(x, y, z), half_extent);
      }
    }
  });
  return grid;
}

void write_occupancy_grid(const std::filesystem::path& file, const OccupancyGrid& grid) {
  io::write_atomically(file, [&](std::ostream& out) {
    out.precision(17);
    out << kMagic << "\nresolution " << grid.resolution_m << "\norigin " << grid.origin_m.x() << ' '
        << grid.origin_m.y() << ' ' << grid.origin_m.z() << "\nsize " << grid.size.x() << ' '
        << grid.size.y() << ' ' << grid.size.z()
        << "\norder x-fastest\nstates 0=outside 1=free 2=occupied\ndata rle-u8-u32le\nend_header\n";
    std::size_t i = 0;
    while (i < grid.states.size()) {
      std::size_t j = i;
      while (j < grid.states.size() && grid.states[j] == grid.states[i] && j - i < 0xffffffffu) ++j;
      const auto run = static_cast<std::uint32_t>(j - i);
      const char record[5] = {static_cast<char>(grid.states[i]), static_cast<char>(run & 0xff),
                              static_cast<char>((run >> 8) & 0xff),
                              static_cast<char>((run >> 16) & 0xff),
                              static_cast<char>((run >> 24) & 0xff)};
      out.write(record, 5);
      i = j;
    }
  });
}

OccupancyGrid read_occupancy_grid(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(at_file(file, "cannot open"));
  std::string line;
  std::getline(in, line);
  if (line != kMagic) throw InputError(at_file(file, "not a minemap occupancy file"));
  OccupancyGrid grid;
  std::size_t line_number = 1;
  bool have_size = false;
  while (std::getline(in, line)) {
    ++line_number;
    if (line == "end_header") break;
    std::istringstream fields(line);
    std::string key;
    fields >> key;
    if (key == "resolution") fields >> grid.resolution_m;
    if (key == "origin") fields >> grid.origin_m.x() >> grid.origin_m.y() >> grid.origin_m.z();
    if (key == "size") {
      fields >> grid.size.x() >> grid.size.y() >> grid.size.z();
      have_size = true;
    }
    if (!fields && key != "order" && key != "states" && key != "data") {
      throw InputError(at_line(file, line_number, "malformed header line '" + line + "'"));
    }
  }
  if (!have_size || (grid.size.array() <= 0).any() || !(grid.resolution_m > 0.0)) {
    throw InputError(at_file(file, "header lacks a positive size or resolution"));
  }
  // As many voxels as ground_truth_occupancy writes at most; more is a corrupt header (and
  // the product of three ints could overflow).
  constexpr double kMaxVoxels = 1e9;
  if (grid.size.cast<double>().prod() > kMaxVoxels) {
    throw InputError(at_file(file, "size " + std::to_string(grid.size.x()) + " x " +
                                       std::to_string(grid.size.y()) + " x " +
                                       std::to_string(grid.size.z()) + " exceeds 1e9 voxels"));
  }
  const std::size_t total = static_cast<std::size_t>(grid.size.x()) *
                            static_cast<std::size_t>(grid.size.y()) *
                            static_cast<std::size_t>(grid.size.z());
  grid.states.reserve(total);
  unsigned char record[5];
  while (grid.states.size() < total && in.read(reinterpret_cast<char*>(record), 5)) {
    const std::uint32_t run = record[1] | (record[2] << 8) | (record[3] << 16) |
                              (static_cast<std::uint32_t>(record[4]) << 24);
    if (record[0] > 2 || run == 0 || grid.states.size() + run > total) {
      throw InputError(at_file(file, "corrupt run at voxel " + std::to_string(grid.states.size())));
    }
    grid.states.insert(grid.states.end(), run, static_cast<VoxelState>(record[0]));
  }
  if (grid.states.size() != total) {
    throw InputError(at_file(file, "data ends after " + std::to_string(grid.states.size()) +
                                       " of " + std::to_string(total) + " voxels"));
  }
  return grid;
}

}  // namespace minemap::sim
