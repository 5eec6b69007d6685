#pragma once
/// @file
/// Order statistics for reporting results and benchmark figures.

#include <algorithm>
#include <vector>

namespace wirefit {

/// Median of the values (mean of the two middle ones for an even count); 0 when empty.
inline double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace wirefit
