#pragma once
// Motion helpers shared by the simulated robots (sim/src only).
#include <algorithm>

namespace wirefit::sim {

/// Move `value` toward `target` by at most `step`: a velocity following its
/// command within an acceleration limit, one frame at a time.
inline double approach(double value, double target, double step) noexcept {
  return value + std::clamp(target - value, -step, step);
}

}  // namespace wirefit::sim
