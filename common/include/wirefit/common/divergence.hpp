#pragma once
/// @file
/// Divergence detection (§7.6.2): "If the value of chosen actions consistently
/// rose above 0.5 the controller was judged to have diverged beyond redemption."

#include "wirefit/common/parameters.hpp"

namespace wirefit {

/// Counts consecutive chosen-action values above the threshold.
/// Real-time safe.
class DivergenceMonitor {
 public:
  explicit DivergenceMonitor(const DivergenceParameters& parameters) noexcept
      : parameters_(parameters) {}

  /// Record the value of a chosen action; true exactly when this value
  /// completes a run of `window` suspicious values (then the run restarts).
  bool observe(double chosen_value) noexcept {
    if (!parameters_.enabled) return false;
    if (!(chosen_value <= parameters_.threshold)) {  // NaN counts as suspicious
      if (++run_ >= parameters_.window) {
        run_ = 0;
        return true;
      }
      return false;
    }
    run_ = 0;
    return false;
  }
  void reset() noexcept { run_ = 0; }
  int run() const noexcept { return run_; }

 private:
  DivergenceParameters parameters_;
  int run_ = 0;
};

}  // namespace wirefit
