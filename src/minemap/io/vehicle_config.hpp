#pragma once
// The vehicle a feasible domain is computed for: its body as a box, the margin kept from
// rock and obstacles, and what its running gear can climb. Read from YAML or JSON, see
// docs/feasible.md.

#include <filesystem>
#include <string>

namespace minemap::io {

struct VehicleConfig {
  std::string name = "vehicle";
  double length_m = 0.0;
  double width_m = 0.0;
  double height_m = 0.0;              // floor to the highest point of the body
  double margin_m = 0.0;              // kept free on every side and above the body
  double ground_clearance_m = 0.0;    // floor to the underside of the body
  double max_slope_deg = 0.0;         // steepest floor it may stand on
  double max_step_m = 0.0;            // highest floor step its wheels or tracks climb
  double min_turning_radius_m = 0.0;  // of the body's centre; 0: turns on the spot

  // Throws InputError naming the first bad field.
  void validate() const;
};

// Throws InputError naming the file and the key for a missing file, a parse error, a
// missing or unknown key, a non-number or a value out of range.
[[nodiscard]] VehicleConfig read_vehicle_config(const std::filesystem::path& file);

// YAML (.yaml, .yml) or JSON (.json) by extension; written atomically.
void write_vehicle_config(const std::filesystem::path& file, const VehicleConfig& vehicle);

}  // namespace minemap::io
