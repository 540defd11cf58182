#include "minemap/eval/statistics.hpp"

#include <algorithm>
#include <cmath>

#include "minemap/core/error.hpp"

namespace minemap::eval {

ErrorStatistics compute_statistics(const std::vector<double>& errors) {
  if (errors.empty()) throw InputError("no error values: the trajectories share no poses");
  ErrorStatistics s;
  s.pairs = errors.size();
  const double n = static_cast<double>(errors.size());
  for (double e : errors) {
    s.mean += e;
    s.sse += e * e;
  }
  s.mean /= n;
  s.rmse = std::sqrt(s.sse / n);
  double squares = 0.0;
  for (double e : errors) squares += (e - s.mean) * (e - s.mean);
  s.std = std::sqrt(squares / n);
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  s.min = sorted.front();
  s.max = sorted.back();
  const std::size_t middle = sorted.size() / 2;
  s.median = sorted.size() % 2 ? sorted[middle] : 0.5 * (sorted[middle - 1] + sorted[middle]);
  return s;
}

}  // namespace minemap::eval
