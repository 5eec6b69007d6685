#pragma once
/// @file
/// The one plant interface of the simulation suite. A plant knows nothing of
/// the learner: it is reset with a seed, observed, stepped with an action in
/// [-1, 1]^n at its control period, and reports reward, termination and
/// irrelevant transitions (§5.1). One robot may serve several behaviours
/// that share its actuators (§6.1, Fig 6.3: the Nomad's wandering and target
/// pursuit see the same camera and drive the same wheels); each behaviour
/// has its own state, validity and reward. A plant may veto actions (§5.4).
///
/// `Task` is the special case of one behaviour, written without behaviour
/// indices. `DelayedPlant` (delayed_plant.hpp) adds sensing and actuation
/// delays to any plant; `ControlLoop` (control_loop.hpp) runs one.

#include <cstdint>
#include <span>
#include <string_view>

namespace wirefit::sim {

/// What one step produced, for one behaviour.
struct StepResult {
  double reward = 0.0;      ///< raw reward (the learner applies Eq 3.6)
  bool terminal = false;    ///< the episode ended in a terminating state
  bool irrelevant = false;  ///< the transition must not be learned across (e.g. a new target)
};

/// A plant serving `behaviour_count()` behaviours that share its actuators.
class Plant {
 public:
  virtual ~Plant() = default;
  virtual std::string_view name() const noexcept = 0;
  virtual int behaviour_count() const noexcept = 0;
  virtual std::string_view behaviour_name(int behaviour) const noexcept = 0;
  virtual int state_size(int behaviour) const noexcept = 0;
  /// The actuators are shared: one action size for every behaviour.
  virtual int action_size() const noexcept = 0;
  /// Control period in seconds (used by --realtime).
  virtual double control_period() const noexcept = 0;
  /// Start again from the plant's initial conditions, drawn from `seed`.
  virtual void reset(std::uint64_t seed) = 0;
  /// Behaviour `behaviour`'s current observation.
  virtual std::span<const double> state(int behaviour) const noexcept = 0;
  /// False when this behaviour's sensing is suspect (its target is not in
  /// view, say): it may still act, but learns nothing from the step (§5.1).
  virtual bool state_valid(int behaviour) const noexcept { return (void)behaviour, true; }
  /// Execute `action` (each component in [-1, 1]) for one control period;
  /// `results[b]` receives behaviour b's reward and flags
  /// (results.size() == behaviour_count()).
  virtual void step(std::span<const double> action, std::span<StepResult> results) = 0;
  /// The plant's safety system (§5.4), asked before every step: return true
  /// to refuse `proposed` and execute `actual` (fill it) instead. Default:
  /// nothing is ever vetoed.
  virtual bool veto(std::span<const double> proposed, std::span<double> actual) {
    (void)proposed, (void)actual;
    return false;
  }
  /// Eq 5.4: the reward r(x_t, u_proposed, x_{t+1}) that a vetoed action
  /// deserves in behaviour `behaviour`'s terms, given the step that executed
  /// the actual action instead. Default: the executed step's reward.
  virtual double vetoed_reward(int behaviour, std::span<const double> proposed,
                               const StepResult& executed) const {
    (void)behaviour, (void)proposed;
    return executed.reward;
  }
};

/// A plant with one behaviour, written without behaviour indices: the
/// boat, the cart-pole, the 1-D tracker. Everything that runs plants runs
/// tasks too.
class Task : public Plant {
 public:
  virtual int state_size() const noexcept = 0;
  virtual std::span<const double> state() const noexcept = 0;
  virtual bool state_valid() const noexcept { return true; }
  virtual StepResult step(std::span<const double> action) = 0;
  /// Eq 5.4 for the one behaviour, as `Plant::vetoed_reward`.
  virtual double vetoed_reward(std::span<const double> proposed, const StepResult& executed) const {
    (void)proposed;
    return executed.reward;
  }

  int behaviour_count() const noexcept final { return 1; }
  std::string_view behaviour_name(int) const noexcept final { return name(); }
  int state_size(int) const noexcept final { return state_size(); }
  std::span<const double> state(int) const noexcept final { return state(); }
  bool state_valid(int) const noexcept final { return state_valid(); }
  void step(std::span<const double> action, std::span<StepResult> results) final {
    results[0] = step(action);
  }
  double vetoed_reward(int, std::span<const double> proposed, const StepResult& executed) const final {
    return vetoed_reward(proposed, executed);
  }
};

/// Something that chooses actions and may learn: the learner, a hand-coded
/// baseline, a random controller. It sees what its behaviour observes.
class Controller {
 public:
  virtual ~Controller() = default;
  /// Choose an action for the current observation `state`.
  virtual void act(std::span<const double> state, std::span<double> action) = 0;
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
  /// When the controller's own safety filter (§5.4: the client's
  /// acceleration limits) changed its last action: the action it proposed
  /// before the filter; empty otherwise. The loop then hands the step to
  /// `observe_vetoed` as it does a plant's veto, so that the proposal learns
  /// the reward it deserves (Eq 5.4) instead of rising unchecked.
  virtual std::span<const double> filtered_proposal() const noexcept { return {}; }
  /// Evaluation of what was learned: while on, act without exploration and
  /// learn nothing. Default: nothing changes (hand-coded and random
  /// controllers have nothing to freeze).
  virtual void set_evaluating(bool on) { (void)on; }
};

}  // namespace wirefit::sim
