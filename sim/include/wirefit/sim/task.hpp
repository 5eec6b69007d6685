#pragma once
/// @file
/// The plant/task interface of the simulation suite. It knows nothing of the
/// learner: a task is reset with a seed, observed (state and validity),
/// stepped with an action in [-1, 1]^n at its control period, and reports
/// reward, termination and irrelevant transitions (§5.1). A plant may veto
/// actions (§5.4); `DelayedTask` adds sensing and actuation delays.

#include <cstdint>
#include <span>
#include <string_view>

namespace wirefit::sim {

/// What one step produced.
struct StepResult {
  double reward = 0.0;      ///< raw reward (the learner applies Eq 3.6)
  bool terminal = false;    ///< the episode ended in a terminating state
  bool irrelevant = false;  ///< the transition must not be learned across (e.g. a new target)
};

class Task {
 public:
  virtual ~Task() = default;
  virtual std::string_view name() const noexcept = 0;
  virtual int state_size() const noexcept = 0;
  virtual int action_size() const noexcept = 0;
  /// Control period in seconds (used by --realtime).
  virtual double control_period() const noexcept = 0;
  /// Start again from the task's initial conditions, drawn from `seed`.
  virtual void reset(std::uint64_t seed) = 0;
  /// The current observation.
  virtual std::span<const double> state() const noexcept = 0;
  /// False when the sensing is suspect: act on it, never learn from it (§5.1).
  virtual bool state_valid() const noexcept { return true; }
  /// Apply an action (each component in [-1, 1]) for one control period.
  virtual StepResult step(std::span<const double> action) = 0;

  /// The plant's safety system (§5.4), asked before every step: return true
  /// to refuse `proposed` and execute `actual` (fill it) instead. Default:
  /// nothing is ever vetoed.
  virtual bool veto(std::span<const double> proposed, std::span<double> actual) {
    (void)proposed, (void)actual;
    return false;
  }
  /// Eq 5.4: the reward r(x_t, u_proposed, x_{t+1}) that a vetoed action
  /// deserves, given the step that executed the actual action instead.
  /// Default: the executed step's reward.
  virtual double vetoed_reward(std::span<const double> proposed, const StepResult& executed) const {
    (void)proposed;
    return executed.reward;
  }
};

/// Something that chooses actions and may learn: the learner, a hand-coded
/// baseline, a random controller.
class Controller {
 public:
  virtual ~Controller() = default;
  /// Choose an action for the current state of `task`.
  virtual void act(const Task& task, std::span<double> action) = 0;
  /// Observe the transition that the last action caused (learners learn).
  virtual void observe(std::span<const double> state, std::span<const double> action,
                       std::span<const double> next_state, const StepResult& result,
                       bool state_valid) {
    (void)state, (void)action, (void)next_state, (void)result, (void)state_valid;
  }
  /// Observe a step whose proposed action the plant vetoed (§5.4): `actual`
  /// was executed and earned `result.reward`; `proposed_reward` is what the
  /// proposed action deserves (Eq 5.4). Default: observe the executed step
  /// alone (Eq 5.1).
  virtual void observe_vetoed(std::span<const double> state, std::span<const double> proposed,
                              std::span<const double> actual, std::span<const double> next_state,
                              const StepResult& result, double proposed_reward, bool state_valid) {
    (void)proposed, (void)proposed_reward;
    observe(state, actual, next_state, result, state_valid);
  }
};

}  // namespace wirefit::sim
