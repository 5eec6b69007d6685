#pragma once
/// @file
/// Several behaviours sharing one plant (§6.1, §6.6). On the Nomad 200 the
/// wandering and target pursuit behaviours see the same camera and drive the
/// same wheels, but each has its own state, validity and reward. An arbiter
/// decides which behaviour drives a step; every behaviour learns from every
/// step, whoever drove it ("learning from other behaviours", §2.4.2 and
/// §6.6), when its own state was valid.
///
/// The single-task control loop of Fig 3.7 (`ControlLoop`) is this loop
/// with one behaviour.

#include <chrono>
#include <cstdint>
#include <functional>
#include <span>
#include <string_view>
#include <vector>

#include "wirefit/sim/task.hpp"

namespace wirefit::sim {

/// A plant serving `behaviour_count()` behaviours that share its actuators.
class BehaviourPlant {
 public:
  virtual ~BehaviourPlant() = default;
  virtual std::string_view name() const noexcept = 0;
  virtual int behaviour_count() const noexcept = 0;
  virtual std::string_view behaviour_name(int behaviour) const noexcept = 0;
  virtual int state_size(int behaviour) const noexcept = 0;
  /// The actuators are shared: one action size for every behaviour.
  virtual int action_size() const noexcept = 0;
  virtual double control_period() const noexcept = 0;
  virtual void reset(std::uint64_t seed) = 0;
  virtual std::span<const double> state(int behaviour) const noexcept = 0;
  /// False when this behaviour's sensing is suspect (its target is not in
  /// view, say): it may still act, but learns nothing from the step (§5.1).
  virtual bool state_valid(int behaviour) const noexcept { return (void)behaviour, true; }
  /// Execute `action` for one control period; `results[b]` receives
  /// behaviour b's reward and flags (results.size() == behaviour_count()).
  virtual void step(std::span<const double> action, std::span<StepResult> results) = 0;
  /// The plant's safety system (§5.4), as `Task::veto`.
  virtual bool veto(std::span<const double> proposed, std::span<double> actual) {
    (void)proposed, (void)actual;
    return false;
  }
  /// Eq 5.4 for the behaviour that proposed the vetoed action, as `Task::vetoed_reward`.
  virtual double vetoed_reward(int behaviour, std::span<const double> proposed,
                               const StepResult& executed) const {
    (void)behaviour, (void)proposed;
    return executed.reward;
  }
};

/// One task as a plant with one behaviour.
class SingleBehaviour final : public BehaviourPlant {
 public:
  explicit SingleBehaviour(Task& task) : task_(task) {}
  std::string_view name() const noexcept override { return task_.name(); }
  int behaviour_count() const noexcept override { return 1; }
  std::string_view behaviour_name(int) const noexcept override { return task_.name(); }
  int state_size(int) const noexcept override { return task_.state_size(); }
  int action_size() const noexcept override { return task_.action_size(); }
  double control_period() const noexcept override { return task_.control_period(); }
  void reset(std::uint64_t seed) override { task_.reset(seed); }
  std::span<const double> state(int) const noexcept override { return task_.state(); }
  bool state_valid(int) const noexcept override { return task_.state_valid(); }
  void step(std::span<const double> action, std::span<StepResult> results) override {
    results[0] = task_.step(action);
  }
  bool veto(std::span<const double> proposed, std::span<double> actual) override {
    return task_.veto(proposed, actual);
  }
  double vetoed_reward(int, std::span<const double> proposed, const StepResult& executed) const override {
    return task_.vetoed_reward(proposed, executed);
  }
  Task& task() noexcept { return task_; }

 private:
  Task& task_;
};

/// One behaviour of a plant seen as a Task, which is what controllers act
/// on. Its state, validity and sizes are the behaviour's. It is a view:
/// `step` and `reset` throw std::logic_error (the loop steps the plant).
class BehaviourView final : public Task {
 public:
  BehaviourView(BehaviourPlant& plant, int behaviour) : plant_(plant), behaviour_(behaviour) {}
  std::string_view name() const noexcept override { return plant_.behaviour_name(behaviour_); }
  int state_size() const noexcept override { return plant_.state_size(behaviour_); }
  int action_size() const noexcept override { return plant_.action_size(); }
  double control_period() const noexcept override { return plant_.control_period(); }
  void reset(std::uint64_t seed) override;
  std::span<const double> state() const noexcept override { return plant_.state(behaviour_); }
  bool state_valid() const noexcept override { return plant_.state_valid(behaviour_); }
  StepResult step(std::span<const double> action) override;
  int behaviour() const noexcept { return behaviour_; }

 private:
  BehaviourPlant& plant_;
  int behaviour_;
};

/// Chooses the behaviour that drives the next step, from the plant as it is now.
using Arbiter = std::function<int(const BehaviourPlant&)>;

/// The control loop of Fig 3.7 for a plant with behaviours: the arbiter's
/// behaviour acts, the plant's safety system may veto, the plant steps, and
/// every behaviour's controller observes the step in its own terms (its
/// state before and after, its reward, the action executed). The driving
/// controller of a vetoed step observes it with `observe_vetoed`; the others
/// observe the executed action.
class BehaviourLoop {
 public:
  /// One controller per behaviour, in behaviour order; they must outlive the
  /// loop. Without an arbiter behaviour 0 always drives. Throws
  /// std::invalid_argument when the controllers do not match the plant.
  BehaviourLoop(BehaviourPlant& plant, std::vector<Controller*> controllers, Arbiter arbiter = {},
                bool realtime = false);

  /// One control step; returns the behaviour that drove it. Throws
  /// std::out_of_range if the arbiter names no behaviour.
  int step();
  /// Behaviour b's result of the last step.
  const StepResult& result(int behaviour) const { return results_.at(static_cast<std::size_t>(behaviour)); }

  /// Per behaviour: steps it drove, steps on which its state was invalid,
  /// its irrelevant and terminal transitions; and for the loop, the steps
  /// and the vetoed steps.
  struct Counts {
    std::uint64_t steps = 0, vetoed = 0;
    std::vector<std::uint64_t> driven, invalid, irrelevant, terminal;
  };
  const Counts& counts() const noexcept { return counts_; }

 private:
  BehaviourPlant& plant_;
  std::vector<Controller*> controllers_;
  std::vector<BehaviourView> views_;
  Arbiter arbiter_;
  bool realtime_;
  std::chrono::steady_clock::duration period_;
  std::chrono::steady_clock::time_point start_;
  std::vector<std::vector<double>> states_;
  std::vector<char> valid_;
  std::vector<StepResult> results_;
  std::vector<double> action_, actual_;
  Counts counts_;
};

}  // namespace wirefit::sim
