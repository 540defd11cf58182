#include "minemap/io/vehicle_config.hpp"

#include <array>
#include <cmath>
#include <opencv2/core.hpp>
#include <set>
#include <sstream>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/config_document.hpp"

namespace minemap::io {

namespace fs = std::filesystem;

namespace {

struct NumberKey {
  const char* name;
  double VehicleConfig::*field;
  bool required;
};

constexpr std::array<NumberKey, 8> kNumberKeys{{
    {"length_m", &VehicleConfig::length_m, true},
    {"width_m", &VehicleConfig::width_m, true},
    {"height_m", &VehicleConfig::height_m, true},
    {"margin_m", &VehicleConfig::margin_m, true},
    {"ground_clearance_m", &VehicleConfig::ground_clearance_m, true},
    {"max_slope_deg", &VehicleConfig::max_slope_deg, true},
    {"max_step_m", &VehicleConfig::max_step_m, true},
    {"min_turning_radius_m", &VehicleConfig::min_turning_radius_m, false},
}};

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void require_range(const std::string& key, double value, double lo, double hi, bool lo_open) {
  const bool ok = std::isfinite(value) && (lo_open ? value > lo : value >= lo) && value <= hi;
  if (!ok) {
    throw InputError("vehicle key '" + key + "' is " + num(value) + ": must be " +
                     (lo_open ? "> " : ">= ") + num(lo) + " and <= " + num(hi));
  }
}

}  // namespace

void VehicleConfig::validate() const {
  require_range("length_m", length_m, 0.0, 50.0, true);
  require_range("width_m", width_m, 0.0, 20.0, true);
  require_range("height_m", height_m, 0.0, 20.0, true);
  require_range("margin_m", margin_m, 0.0, 5.0, false);
  require_range("ground_clearance_m", ground_clearance_m, 0.0, height_m, false);
  require_range("max_slope_deg", max_slope_deg, 0.0, 60.0, true);
  require_range("max_step_m", max_step_m, 0.0, 5.0, true);
  require_range("min_turning_radius_m", min_turning_radius_m, 0.0, 100.0, false);
  if (ground_clearance_m >= height_m) {
    throw InputError("vehicle key 'ground_clearance_m' (" + num(ground_clearance_m) +
                     ") must be below height_m (" + num(height_m) + ")");
  }
}

VehicleConfig read_vehicle_config(const fs::path& file) {
  if (!fs::is_regular_file(file)) throw InputError(at_file(file, "vehicle file not found"));
  const std::string extension = file.extension().string();
  if (extension != ".yaml" && extension != ".yml" && extension != ".json") {
    throw InputError(at_file(file, "vehicle file must end in .yaml, .yml or .json"));
  }
  const nlohmann::json root = read_config_document(file, "vehicle file");
  if (!root.is_object()) {
    throw InputError(at_file(file, "cannot parse vehicle file (expected a map of keys)"));
  }
  std::set<std::string> known{"name"};
  for (const NumberKey& k : kNumberKeys) known.insert(k.name);
  for (const auto& item : root.items()) {
    if (!known.contains(item.key()))
      throw InputError(at_file(file, "unknown key '" + item.key() + "'"));
  }
  VehicleConfig vehicle;
  if (root.contains("name") && !root["name"].is_null()) {
    if (!root["name"].is_string()) throw InputError(at_file(file, "key 'name' is not a string"));
    vehicle.name = root["name"].get<std::string>();
  }
  for (const NumberKey& k : kNumberKeys) {
    if (!root.contains(k.name) || root[k.name].is_null()) {
      if (k.required)
        throw InputError(at_file(file, std::string("key '") + k.name + "' is missing"));
      continue;
    }
    const nlohmann::json& n = root[k.name];
    if (!n.is_number() || !std::isfinite(n.get<double>())) {
      throw InputError(at_file(file, std::string("key '") + k.name + "' is not a number"));
    }
    vehicle.*k.field = n.get<double>();
  }
  try {
    vehicle.validate();
  } catch (const InputError& e) {
    throw InputError(at_file(file, e.what()));
  }
  return vehicle;
}

void write_vehicle_config(const fs::path& file, const VehicleConfig& vehicle) {
  const bool json = file.extension() == ".json";
  cv::FileStorage storage(json ? ".json" : ".yaml",
                          cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  storage << "name" << vehicle.name;
  for (const NumberKey& k : kNumberKeys) storage << k.name << vehicle.*k.field;
  write_text_atomically(file, storage.releaseAndGetString());
}

}  // namespace minemap::io
