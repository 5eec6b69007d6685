#pragma once
/// @file
/// Summary statistics for reporting results and benchmark figures.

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

/// Mean of `values[from, to)` (`to` clipped to the size); 0 for an empty range.
inline double mean_of(const std::vector<double>& values, std::size_t from, std::size_t to) noexcept {
  to = std::min(to, values.size());
  if (from >= to) return 0.0;
  double sum = 0.0;
  for (std::size_t i = from; i < to; ++i) sum += values[i];
  return sum / static_cast<double>(to - from);
}

}  // namespace wirefit
