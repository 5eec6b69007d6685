#pragma once
/// @file
/// Adaptive thinks per action for a fixed loop period (§5.2): when an
/// iteration overruns its period, think less; when it leaves idle time,
/// think more. The thesis adjusted by one step with a dead band of a third of
/// the period (2 to 4 video frames around 3); this controller does the same
/// with a step proportional to the current count, so it settles quickly for
/// both 10 and 1000 thinks.

#include <algorithm>
#include <chrono>

namespace wirefit {

class AdaptiveThinks {
 public:
  /// `period`: the loop's fixed period; `band`: fraction of the period
  /// inside which no change is made (§5.2 uses 1/3).
  AdaptiveThinks(std::chrono::nanoseconds period, int initial, int minimum, int maximum,
                 double band = 1.0 / 3.0, double step = 0.1) noexcept
      : period_(period), thinks_(std::clamp(initial, minimum, maximum)), minimum_(minimum),
        maximum_(maximum), band_(band), step_(step) {}

  /// Record how long the last iteration took (state valid to state valid) and
  /// return the thinks for the next one. Real-time safe.
  int update(std::chrono::nanoseconds iteration) noexcept {
    const double ratio = static_cast<double>(iteration.count()) / static_cast<double>(period_.count());
    const int delta = std::max(1, static_cast<int>(thinks_ * step_));
    if (ratio > 1.0 + band_) {
      thinks_ = std::max(minimum_, thinks_ - 2 * delta);  // overrun: back off faster than we grow
      ++overruns_;
    } else if (ratio < 1.0 - band_) {
      thinks_ = std::min(maximum_, thinks_ + delta);
    }
    return thinks_;
  }

  /// Finer control: from the measured time of the thinking itself, aim the
  /// iteration at 90% of the period (the rest is margin for jitter). Real-time safe.
  int update(std::chrono::nanoseconds iteration, std::chrono::nanoseconds think_time) noexcept {
    if (thinks_ > 0 && think_time.count() > 0) {
      const double per_think = static_cast<double>(think_time.count()) / thinks_;
      const double spare = 0.9 * static_cast<double>(period_.count()) -
                           static_cast<double>(iteration.count());
      const int target = thinks_ + static_cast<int>(spare / per_think);
      if (iteration > period_) ++overruns_;
      thinks_ = std::clamp((thinks_ + target) / 2, minimum_, maximum_);
      return thinks_;
    }
    return update(iteration);
  }

  int thinks() const noexcept { return thinks_; }
  long overruns() const noexcept { return overruns_; }

 private:
  std::chrono::nanoseconds period_;
  int thinks_;
  int minimum_;
  int maximum_;
  double band_;
  double step_;
  long overruns_ = 0;
};

}  // namespace wirefit
