#include "minemap/sim/rig.hpp"

#include <array>
#include <cmath>
#include <memory>
#include <numbers>
#include <sstream>

#include "minemap/core/error.hpp"
#include "minemap/sim/random.hpp"

namespace minemap::sim {

namespace {

constexpr double kSampleStep_m = 0.05;
constexpr double kSmoothing_m = 1.5;  // half window of the centre-line smoothing
constexpr double kTurnRate_radps = 0.6;
// --out-and-back turns this far before the roadway's end: nearer, its blank end wall fills the
// view and leaves no feature (a 295 m out-and-back was lost 1.5 m from it and never
// relocalized; the loop layout's legs go on past its corners for the same reason).
constexpr double kOutAndBackTurnBeforeEnd_m = 6.0;

// The centre line resampled every kSampleStep_m and smoothed, so corners become curves.
class SmoothPath {
 public:
  SmoothPath(const std::vector<Eigen::Vector2d>& route, bool closed) : closed_(closed) {
    std::vector<Eigen::Vector2d> raw;
    for (std::size_t i = 0; i + 1 < route.size(); ++i) {
      const Eigen::Vector2d step = route[i + 1] - route[i];
      const int n = std::max(1, static_cast<int>(std::round(step.norm() / kSampleStep_m)));
      for (int k = 0; k < n; ++k) raw.push_back(route[i] + step * (static_cast<double>(k) / n));
    }
    if (!closed) raw.push_back(route.back());
    const auto count = static_cast<long>(raw.size());
    const long half = static_cast<long>(kSmoothing_m / kSampleStep_m);
    for (long i = 0; i < count; ++i) {
      Eigen::Vector2d sum = Eigen::Vector2d::Zero();
      long used = 0;
      const long h = closed ? half : std::min({half, i, count - 1 - i});
      for (long k = -h; k <= h; ++k) {
        sum += raw[static_cast<std::size_t>(((i + k) % count + count) % count)];
        ++used;
      }
      points_.push_back(sum / static_cast<double>(used));
    }
    length_ = kSampleStep_m * static_cast<double>(closed ? count : count - 1);
  }
  [[nodiscard]] double length() const { return length_; }
  [[nodiscard]] Eigen::Vector2d at(double s) const {
    const auto n = static_cast<long>(points_.size());
    double u = s / kSampleStep_m;
    if (closed_) {
      u = std::fmod(u, static_cast<double>(n));
      if (u < 0) u += static_cast<double>(n);
    } else {
      u = std::clamp(u, 0.0, static_cast<double>(n - 1));
    }
    const long i = std::min(static_cast<long>(u), n - 1);
    const long j = closed_ ? (i + 1) % n : std::min(i + 1, n - 1);
    const double f = u - static_cast<double>(i);
    return (1.0 - f) * points_[static_cast<std::size_t>(i)] +
           f * points_[static_cast<std::size_t>(j)];
  }
  [[nodiscard]] double heading(double s) const {
    const Eigen::Vector2d d = at(s + 0.5) - at(s - 0.5);
    return std::atan2(d.y(), d.x());
  }

 private:
  bool closed_;
  std::vector<Eigen::Vector2d> points_;
  double length_ = 0.0;
};

// Sway, bounce and rotations: per channel a sum of three sines with seeded
// frequencies and phases.
class Wobble {
 public:
  struct Channel {
    double amplitude, f_lo, f_hi;
  };
  // rotation_rate multiplies the frequencies of the three rotation channels.
  Wobble(std::uint64_t seed, const std::array<Channel, 5>& channels, double rotation_rate)
      : channels_(channels) {
    for (std::size_t c = 0; c < 5; ++c) {
      for (std::size_t k = 0; k < 3; ++k) {
        const std::uint64_t key = hash_key(seed, 0x77, c * 3 + k);
        freq_[c][k] = channels[c].f_lo + (channels[c].f_hi - channels[c].f_lo) * unit_float(key);
        if (c >= 2) freq_[c][k] *= rotation_rate;
        phase_[c][k] = 2.0 * std::numbers::pi * unit_float(mix64(key));
      }
    }
  }
  // lateral m, vertical m, yaw, pitch, roll rad
  [[nodiscard]] double value(std::size_t c, double t) const {
    double v = 0.0;
    for (std::size_t k = 0; k < 3; ++k) {
      v += std::sin(2.0 * std::numbers::pi * freq_[c][k] * t + phase_[c][k]);
    }
    return channels_[c].amplitude * v / 3.0;
  }

 private:
  std::array<Channel, 5> channels_;
  double freq_[5][3]{};
  double phase_[5][3]{};
};

std::string num(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

}  // namespace

void RigMotionConfig::validate() const {
  if (!(speed_mps > 0.0 && speed_mps <= 10.0)) {
    throw InputError("sim: speed " + num(speed_mps) + " m/s outside (0, 10]");
  }
  if (!(rate_hz >= 1.0 && rate_hz <= 120.0)) {
    throw InputError("sim: frame rate " + num(rate_hz) + " Hz outside [1, 120]");
  }
  if (max_frames < 0) throw InputError("sim: frame limit " + std::to_string(max_frames) + " < 0");
  if (!(laps >= 1.0 && laps <= 100.0)) {
    throw InputError("sim: laps " + num(laps) + " outside [1, 100]");
  }
  if (!(shake >= 1.0 && shake <= 20.0)) {
    throw InputError("sim: shake " + num(shake) + " outside [1, 20]");
  }
}

PinholeCamera oak_rgb_camera() { return {640, 480, 465.0, 465.0, 319.5, 239.5, {}}; }

io::StereoPair oak_stereo_pair() {
  const PinholeCamera mono{640, 400, 400.0, 400.0, 319.5, 199.5, {}};
  return {mono, mono, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.075, 0.0, 0.0))};
}

io::RigConfig oak_rig(bool with_stereo) {
  io::RigConfig rig;
  rig.depth_camera = oak_rgb_camera();
  rig.depth_scale = 5000.0;
  if (with_stereo) rig.stereo = oak_stereo_pair();
  return rig;
}

Eigen::Matrix3d body_from_optical() {
  Eigen::Matrix3d r;
  r << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return r;
}

namespace {

// The rig's motion along the smoothed route as a function of time.
class Motion {
 public:
  Motion(const std::vector<Eigen::Vector2d>& route_xy, bool closed, const RigMotionConfig& config)
      : config_(config),
        path_(route_xy, closed),
        handheld_(config.mount == RigMount::kHandheld),
        wobble_(config.seed,
                handheld_ ? std::array<Wobble::Channel, 5>{{{0.08, 0.1, 0.4},
                                                            {0.03, 1.6, 2.0},
                                                            {0.15, 0.15, 0.6},
                                                            {0.08, 0.3, 1.2},
                                                            {0.04, 0.5, 1.5}}}
                          : std::array<Wobble::Channel, 5>{{{0.12, 0.05, 0.2},
                                                            {0.015, 1.0, 3.0},
                                                            {0.03, 0.1, 0.5},
                                                            {0.02, 1.0, 2.5},
                                                            {0.015, 0.8, 2.0}}},
                config.shake) {
    config.validate();
    if (route_xy.size() < 2 || path_.length() < 4.0) {
      throw InputError("sim: route of " + num(path_.length()) + " m is too short for a trajectory");
    }
    s_begin_ = closed ? 0.0 : 1.5;
    closed_ = closed;
    s_end_ = closed                ? config.laps * path_.length()
             : config.out_and_back ? path_.length() - kOutAndBackTurnBeforeEnd_m
                                   : path_.length() - 1.5;
    if (s_end_ < s_begin_ + 1.0) {
      throw InputError("sim: route of " + num(path_.length()) +
                       " m is too short for an out-and-back (it turns " +
                       num(kOutAndBackTurnBeforeEnd_m) + " m before the end)");
    }
    drive_s_ = (s_end_ - s_begin_) / config.speed_mps;
    turn_s_ = config.out_and_back ? std::numbers::pi / kTurnRate_radps : 0.0;
    total_s_ = config.out_and_back ? 2.0 * drive_s_ + turn_s_ : drive_s_;
  }

  [[nodiscard]] double total_s() const { return total_s_; }

  [[nodiscard]] Rigid3d pose(double t) const {
    double s = 0.0, heading_offset = 0.0;
    if (t <= drive_s_) {
      s = s_begin_ + config_.speed_mps * t;
    } else if (t <= drive_s_ + turn_s_) {
      s = s_end_;
      const double u = (t - drive_s_) / turn_s_;
      heading_offset = std::numbers::pi * u * u * (3.0 - 2.0 * u);
    } else {
      s = s_end_ - config_.speed_mps * (t - drive_s_ - turn_s_);
      heading_offset = std::numbers::pi;
    }
    if (closed_) s = std::fmod(s, path_.length());  // the next lap
    const double heading = path_.heading(s) + heading_offset;
    const Eigen::Vector2d left(-std::sin(heading), std::cos(heading));
    const Eigen::Vector2d xy = path_.at(s) + wobble_.value(0, t) * left;
    const Eigen::Matrix3d world_from_body =
        (Eigen::AngleAxisd(heading + wobble_.value(2, t), Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(wobble_.value(3, t), Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(wobble_.value(4, t), Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    const double height = handheld_ ? 1.6 : 1.5;
    return Rigid3d(Eigen::Quaterniond(world_from_body * body_from_optical()),
                   Eigen::Vector3d(xy.x(), xy.y(), height + wobble_.value(1, t)));
  }

 private:
  RigMotionConfig config_;
  SmoothPath path_;
  bool handheld_;
  bool closed_ = false;
  Wobble wobble_;
  double s_begin_ = 0.0, s_end_ = 0.0, drive_s_ = 0.0, turn_s_ = 0.0, total_s_ = 0.0;
};

}  // namespace

RigMotion rig_motion(const std::vector<Eigen::Vector2d>& route_xy, bool closed,
                     const RigMotionConfig& config) {
  auto motion = std::make_shared<const Motion>(route_xy, closed, config);
  return [motion](double t) { return motion->pose(t); };
}

Trajectory rig_trajectory(const std::vector<Eigen::Vector2d>& route_xy, bool closed,
                          const RigMotionConfig& config) {
  const Motion motion(route_xy, closed, config);
  auto frames = static_cast<long>(std::floor(motion.total_s() * config.rate_hz)) + 1;
  if (config.max_frames > 0) frames = std::min<long>(frames, config.max_frames);
  Trajectory trajectory;
  for (long i = 0; i < frames; ++i) {
    const double t = static_cast<double>(i) / config.rate_hz;
    trajectory.push_back({t, motion.pose(t)});
  }
  return trajectory;
}

}  // namespace minemap::sim
