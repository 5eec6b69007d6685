#include "wirefit/common/sanity.hpp"

#include <cmath>

namespace wirefit {

std::string SanityLimits::validate(int size) const {
  if (!lower.empty() && static_cast<int>(lower.size()) != size) {
    return "lower sanity limits have " + std::to_string(lower.size()) + " components, expected " +
           std::to_string(size);
  }
  if (!upper.empty() && static_cast<int>(upper.size()) != size) {
    return "upper sanity limits have " + std::to_string(upper.size()) + " components, expected " +
           std::to_string(size);
  }
  for (std::size_t i = 0; i < lower.size() && i < upper.size(); ++i) {
    if (!(lower[i] <= upper[i])) {
      return "sanity limits of component " + std::to_string(i) + " are empty (lower > upper or NaN)";
    }
  }
  return {};
}

Status check_state(std::span<const double> state, int expected_size,
                   const SanityLimits& limits) noexcept {
  if (static_cast<int>(state.size()) != expected_size) return Status::wrong_size;
  for (double v : state) {
    if (!std::isfinite(v)) return Status::not_finite;
  }
  for (double v : state) {
    if (std::abs(v) > max_state_magnitude) return Status::out_of_limits;
  }
  for (std::size_t i = 0; i < limits.lower.size(); ++i) {
    if (state[i] < limits.lower[i]) return Status::out_of_limits;
  }
  for (std::size_t i = 0; i < limits.upper.size(); ++i) {
    if (state[i] > limits.upper[i]) return Status::out_of_limits;
  }
  return Status::ok;
}

Status check_action(std::span<const double> action, int expected_size) noexcept {
  if (static_cast<int>(action.size()) != expected_size) return Status::wrong_size;
  for (double v : action) {
    if (!std::isfinite(v)) return Status::not_finite;
    if (v < -1.0 || v > 1.0) return Status::action_out_of_range;
  }
  return Status::ok;
}

Status check_experience(const ExperienceView& e, int state_size, int action_size,
                        const SanityLimits& limits) noexcept {
  if (e.invalid) return Status::invalid_data;  // §5.1: act on it, never learn from it
  if (e.irrelevant) return Status::irrelevant;  // §5.1: do not learn across it
  if (Status s = check_state(e.state, state_size, limits); s != Status::ok) return s;
  if (Status s = check_action(e.action, action_size); s != Status::ok) return s;
  if (!e.terminal) {
    if (Status s = check_state(e.next_state, state_size, limits); s != Status::ok) return s;
  } else if (!e.next_state.empty()) {
    // Not learned from, but not garbage either: finite and within the magnitude
    // limit. The sanity limits do not apply (a plant often ends an episode
    // because its state left them).
    if (Status s = check_state(e.next_state, state_size, SanityLimits{}); s != Status::ok) return s;
  }
  if (!std::isfinite(e.reward)) return Status::not_finite;
  return Status::ok;
}

}  // namespace wirefit
