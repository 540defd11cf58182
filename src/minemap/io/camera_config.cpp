#include "minemap/io/camera_config.hpp"

#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/config_document.hpp"

namespace minemap::io {

namespace fs = std::filesystem;

RigConfig tum_freiburg1_rig() {
  RigConfig rig;
  PinholeCamera& c = rig.depth_camera;
  c.width = 640;
  c.height = 480;
  c.fx = 517.3;
  c.fy = 516.5;
  c.cx = 318.6;
  c.cy = 255.3;
  c.distortion = {0.2624, -0.9531, -0.0054, 0.0026, 1.1633};
  rig.depth_scale = 5000.0;
  rig.color_readout_s = kTumFreiburg1ReadoutS;
  rig.depth_synchronized = false;
  return rig;
}

std::optional<RigConfig> named_rig(std::string_view name) {
  if (name == "tum-fr1") return tum_freiburg1_rig();
  return std::nullopt;
}

namespace {

// Reading with a path of keys for messages: "<file>: key 'rgb_camera.fx' ...".
class Reader {
 public:
  Reader(const fs::path& file, const nlohmann::json& node, std::string prefix)
      : file_(file), node_(node), prefix_(std::move(prefix)) {}

  [[nodiscard]] bool has(const std::string& key) const {
    return node_.contains(key) && !node_[key].is_null();
  }
  [[nodiscard]] Reader child(const std::string& key) const {
    require(key);
    if (!node_[key].is_object()) fail(key, "is not a map of keys");
    return Reader(file_, node_[key], prefix_ + key + ".");
  }
  [[nodiscard]] double number(const std::string& key) const {
    require(key);
    return finite(key, node_[key]);
  }
  // An image size in pixels: a whole number from 1 to 65535.
  [[nodiscard]] int pixels(const std::string& key) const {
    const double v = number(key);
    if (!(v >= 1.0 && v <= 65535.0) || v != std::floor(v)) {
      fail(key, "is " + std::to_string(v) + ": must be a whole number of pixels, 1 to 65535");
    }
    return static_cast<int>(v);
  }
  [[nodiscard]] std::vector<double> numbers(const std::string& key, std::size_t size) const {
    require(key);
    const nlohmann::json& n = node_[key];
    if (!n.is_array() || n.size() != size)
      fail(key, "must be a list of " + std::to_string(size) + " numbers");
    std::vector<double> values;
    for (const nlohmann::json& item : n) values.push_back(finite(key, item));
    return values;
  }

 private:
  double finite(const std::string& key, const nlohmann::json& n) const {
    if (!n.is_number()) fail(key, "is not a number");
    const double v = n.get<double>();
    if (!std::isfinite(v)) fail(key, "is not a finite number");
    return v;
  }
  void require(const std::string& key) const {
    if (!has(key)) fail(key, "is missing");
  }
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw InputError(at_file(file_, "key '" + prefix_ + key + "' " + what));
  }
  const fs::path& file_;
  const nlohmann::json& node_;
  std::string prefix_;
};

PinholeCamera read_camera(const Reader& r) {
  PinholeCamera c;
  c.width = r.pixels("width");
  c.height = r.pixels("height");
  c.fx = r.number("fx");
  c.fy = r.number("fy");
  c.cx = r.number("cx");
  c.cy = r.number("cy");
  if (r.has("distortion")) {
    const std::vector<double> d = r.numbers("distortion", 5);
    c.distortion = {d[0], d[1], d[2], d[3], d[4]};
  }
  c.validate();
  return c;
}

Rigid3d read_transform(const Reader& r, const fs::path& file, const std::string& name) {
  const std::vector<double> q = r.numbers("rotation_xyzw", 4);
  const std::vector<double> t = r.numbers("translation_m", 3);
  const Eigen::Quaterniond rotation(q[3], q[0], q[1], q[2]);
  if (std::abs(rotation.norm() - 1.0) > 1e-3) {
    throw InputError(at_file(file, "key '" + name + ".rotation_xyzw' is not a unit quaternion"));
  }
  return Rigid3d(rotation, Eigen::Vector3d(t[0], t[1], t[2]));
}

void write_camera(cv::FileStorage& fs, const std::string& name, const PinholeCamera& c) {
  fs << name << "{";
  fs << "width" << c.width << "height" << c.height << "fx" << c.fx << "fy" << c.fy << "cx" << c.cx
     << "cy" << c.cy;
  fs << "distortion"
     << std::vector<double>{c.distortion.k1, c.distortion.k2, c.distortion.p1, c.distortion.p2,
                            c.distortion.k3};
  fs << "}";
}

void write_transform(cv::FileStorage& fs, const std::string& name, const Rigid3d& t) {
  const Eigen::Quaterniond& q = t.rotation();
  fs << name << "{";
  fs << "rotation_xyzw" << std::vector<double>{q.x(), q.y(), q.z(), q.w()};
  fs << "translation_m"
     << std::vector<double>{t.translation().x(), t.translation().y(), t.translation().z()};
  fs << "}";
}

bool is_config_extension(const fs::path& file) {
  const std::string e = file.extension().string();
  return e == ".yaml" || e == ".yml" || e == ".json";
}

RigConfig read_rig(const Reader& root, const fs::path& file) {
  RigConfig rig;
  rig.depth_camera = read_camera(root.child("depth_camera"));
  if (root.has("depth_scale")) rig.depth_scale = root.number("depth_scale");
  if (!(rig.depth_scale > 0.0))
    throw InputError(at_file(file, "key 'depth_scale' must be positive"));
  if (root.has("rgb_camera")) {
    rig.rgb_camera = read_camera(root.child("rgb_camera"));
    rig.rgb_from_depth = read_transform(root.child("rgb_from_depth"), file, "rgb_from_depth");
  }
  if (root.has("color_readout_s")) rig.color_readout_s = root.number("color_readout_s");
  if (!(rig.color_readout_s >= 0.0 && rig.color_readout_s < 1.0)) {
    throw InputError(at_file(file, "key 'color_readout_s' must be in [0, 1) s"));
  }
  if (root.has("depth_synchronized")) {
    const double synchronized = root.number("depth_synchronized");
    if (synchronized != 0.0 && synchronized != 1.0) {
      throw InputError(at_file(file, "key 'depth_synchronized' must be 0 or 1"));
    }
    rig.depth_synchronized = synchronized == 1.0;
  }
  if (root.has("stereo")) {
    const Reader stereo = root.child("stereo");
    rig.stereo =
        StereoPair{read_camera(stereo.child("left")), read_camera(stereo.child("right")),
                   read_transform(stereo.child("right_from_left"), file, "stereo.right_from_left")};
  }
  return rig;
}

}  // namespace

RigConfig read_rig_config(const fs::path& file) {
  if (!fs::exists(file)) throw InputError(at_file(file, "camera configuration not found"));
  if (!is_config_extension(file)) {
    throw InputError(at_file(file, "camera configuration must end in .yaml, .yml or .json"));
  }
  const nlohmann::json root = read_config_document(file, "camera configuration");
  if (!root.is_object()) {
    throw InputError(at_file(file, "camera configuration is not a map of keys"));
  }
  return read_rig(Reader(file, root, ""), file);
}

void write_rig_config(const fs::path& file, const RigConfig& rig) {
  if (!is_config_extension(file)) {
    throw InputError(at_file(file, "camera configuration must end in .yaml, .yml or .json"));
  }
  cv::FileStorage storage(file.extension() == ".json" ? ".json" : ".yaml",
                          cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  storage << "depth_scale" << rig.depth_scale;
  storage << "color_readout_s" << rig.color_readout_s;
  storage << "depth_synchronized" << (rig.depth_synchronized ? 1 : 0);
  write_camera(storage, "depth_camera", rig.depth_camera);
  if (rig.rgb_camera) {
    write_camera(storage, "rgb_camera", *rig.rgb_camera);
    write_transform(storage, "rgb_from_depth", rig.rgb_from_depth);
  }
  if (rig.stereo) {
    storage << "stereo"
            << "{";
    write_camera(storage, "left", rig.stereo->left);
    write_camera(storage, "right", rig.stereo->right);
    write_transform(storage, "right_from_left", rig.stereo->right_from_left);
    storage << "}";
  }
  write_text_atomically(file, storage.releaseAndGetString());
}

}  // namespace minemap::io
