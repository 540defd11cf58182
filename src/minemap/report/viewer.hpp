#pragma once
// The report's interactive 3D view: the dense cloud, occupied voxels, path and trajectories
// as base64 blobs for viewer.js, which draws them with three.js.

#include <cstddef>
#include <string>

#include "minemap/report/run_report.hpp"

namespace minemap::report::detail {

// Caps that keep the page a few MB; beyond them every k-th element is kept, chosen evenly by
// index so the same input gives the same page.
struct ViewerLimits {
  std::size_t max_points = 300'000;
  std::size_t max_voxels = 200'000;
};

// The section's HTML: toggles, the canvas container, a note saying what is shown, and the
// data blob (<script id="viewer-data" type="application/json">).
[[nodiscard]] std::string viewer_section(const RunReport& report, const ViewerLimits& limits);

}  // namespace minemap::report::detail
