#pragma once
// Summary statistics of an error series, as evo reports them.

#include <vector>

namespace minemap::eval {

struct ErrorStatistics {
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;  // mean of the two middle values for an even count (numpy)
  double std = 0.0;     // population standard deviation (numpy's default ddof=0)
  double min = 0.0;
  double max = 0.0;
  double sse = 0.0;  // sum of squared errors
  std::size_t pairs = 0;
};

// Throws InputError for an empty series.
[[nodiscard]] ErrorStatistics compute_statistics(const std::vector<double>& errors);

}  // namespace minemap::eval
