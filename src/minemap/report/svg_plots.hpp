#pragma once
// The report's SVG plots: the trajectory from above and from the side, and its error.

#include <string>

#include "minemap/report/run_report.hpp"

namespace minemap::report::detail {

// Top view (x-y, equal aspect) and side view (distance along the trajectory vs z), the
// estimate against the ground truth where there is one; empty without an estimate.
[[nodiscard]] std::string trajectory_svg(const RunReport& report);

// Absolute position error over time; empty when report.ape_over_time is.
[[nodiscard]] std::string ape_svg(const RunReport& report);

}  // namespace minemap::report::detail
