#pragma once
// Wall time per stage of a run: every call's duration, summarized as total, median, p95
// and max (timings.json and the report).

#include <algorithm>
#include <chrono>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "minemap/report/run_report.hpp"

namespace minemap::pipeline {

class StageTimer {
 public:
  using Clock = std::chrono::steady_clock;

  // Times fn() as one call of the stage and returns its result.
  template <class Fn>
  decltype(auto) time(const std::string& stage, Fn&& fn) {
    const auto start = Clock::now();
    struct Record {
      StageTimer* timer;
      const std::string& stage;
      Clock::time_point start;
      ~Record() { timer->add(stage, Clock::now() - start); }
    } record{this, stage, start};
    return fn();
  }
  void add(const std::string& stage, Clock::duration elapsed) {
    if (!calls_.contains(stage)) order_.push_back(stage);
    calls_[stage].push_back(std::chrono::duration<double, std::milli>(elapsed).count());
  }
  // One-off stages report no per-call figures.
  void add_once(const std::string& stage, double seconds) {
    once_.insert(stage);
    add(stage, std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds)));
  }

  [[nodiscard]] std::vector<report::StageTiming> summary() const {
    std::vector<report::StageTiming> out;
    for (const std::string& stage : order_) {
      std::vector<double> ms = calls_.at(stage);
      report::StageTiming t;
      t.stage = stage;
      for (double v : ms) t.total_s += v / 1000.0;
      if (!once_.contains(stage)) {
        std::sort(ms.begin(), ms.end());
        t.calls = ms.size();
        t.median_ms = ms[ms.size() / 2];
        t.p95_ms = ms[std::min(ms.size() - 1, (ms.size() * 95) / 100)];
        t.max_ms = ms.back();
      }
      out.push_back(t);
    }
    return out;
  }

  // Every call so far, for a checkpoint; from_json() goes on from it.
  [[nodiscard]] nlohmann::json to_json() const {
    nlohmann::json j = nlohmann::json::array();
    for (const std::string& stage : order_) {
      j.push_back({{"stage", stage}, {"once", once_.contains(stage)}, {"ms", calls_.at(stage)}});
    }
    return j;
  }
  [[nodiscard]] static StageTimer from_json(const nlohmann::json& j) {
    StageTimer t;
    for (const nlohmann::json& s : j) {
      const std::string stage = s.at("stage").get<std::string>();
      t.order_.push_back(stage);
      t.calls_[stage] = s.at("ms").get<std::vector<double>>();
      if (s.at("once").get<bool>()) t.once_.insert(stage);
    }
    return t;
  }

 private:
  std::vector<std::string> order_;
  std::map<std::string, std::vector<double>> calls_;
  std::set<std::string> once_;
};

}  // namespace minemap::pipeline
