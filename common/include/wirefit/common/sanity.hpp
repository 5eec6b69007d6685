#pragma once
/// @file
/// Sanity checks on state and action vectors (§5.1, §6.7.1): a reading
/// outside its physical range ("a velocity approaching the speed of light,
/// backwards") must be ignored by both the learner and the controller.

#include <span>
#include <string>
#include <vector>

#include "wirefit/common/experience.hpp"
#include "wirefit/common/status.hpp"

namespace wirefit {

/// Whatever the limits, a state component beyond ±1e6 is `out_of_limits`:
/// the network's inputs are meant to be scaled to about ±1, and training on
/// values this far outside overflows the weights.
inline constexpr double max_state_magnitude = 1e6;

/// Per-component inclusive bounds on a state vector. Empty vectors mean
/// "finite and within ±max_state_magnitude is enough".
struct SanityLimits {
  std::vector<double> lower;
  std::vector<double> upper;

  /// Empty when the limits are usable for vectors of `size` components.
  std::string validate(int size) const;
};

/// ok, wrong_size, not_finite or out_of_limits (the limits, or beyond
/// ±max_state_magnitude). Real-time safe.
Status check_state(std::span<const double> state, int expected_size,
                   const SanityLimits& limits) noexcept;

/// ok, wrong_size, not_finite or action_out_of_range ([-1, 1]). Real-time safe.
Status check_action(std::span<const double> action, int expected_size) noexcept;

/// Every check an experience must pass before it is learned from, in order:
/// invalid_data, irrelevant, then state, action, next state (of a terminal
/// experience, if given: its size, finiteness and magnitude only) and a
/// finite reward. Real-time safe.
Status check_experience(const ExperienceView& experience, int state_size, int action_size,
                        const SanityLimits& limits) noexcept;

}  // namespace wirefit
