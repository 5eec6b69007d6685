#pragma once
/// @file
/// An experience (x_t, u_t, x_{t+1}, r) as the act side hands it to the learner,
/// with the data-management flags of §5.1 and Fig 3.7 step i.

#include <span>

namespace wirefit {

/// A non-owning view of one experience. Actions are in the learner's units
/// ([-1, 1] per component). The reward is the task's raw reward; the learner
/// applies the transform of Eq 3.6 itself.
struct ExperienceView {
  std::span<const double> state;       ///< x_t
  std::span<const double> action;      ///< u_t, the action actually learned about
  std::span<const double> next_state;  ///< x_{t+1}; ignored (may be empty) when terminal
  double reward = 0.0;                 ///< raw reward r_t
  bool terminal = false;  ///< x_{t+1} is a terminating state: the target is r alone (Fig 3.8)
  bool invalid = false;   ///< the sensing was suspect: never learned from (§5.1)
  bool irrelevant = false;///< the transition is not the learner's concern (e.g. a new target, §5.1)
};

}  // namespace wirefit
