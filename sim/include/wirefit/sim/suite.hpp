#pragma once
/// @file
/// The task suite behind `wirefit-sim`: for each task its score, its
/// evaluation protocol, its hand-coded baseline, and the off-policy data
/// transformations it supports (§2.4.1: phantom targets, mirroring).

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "wirefit/common/replay_transform.hpp"
#include "wirefit/sim/boat_protocol.hpp"
#include "wirefit/sim/cartpole.hpp"
#include "wirefit/sim/track1d.hpp"

namespace wirefit::sim {

/// Every protocol's options plus the off-policy techniques.
struct SimOptions {
  bool realtime = false;
  BoatProtocol boat;
  CartPoleProtocol cartpole;
  TrackProtocol track;
  double phantom = 0.0;    ///< boat: chance that a replay uses a phantom target (1 = only phantoms)
  double boat_baseline_gain = 1.0;   ///< boat: the hand-coded controller's gain scale (BoatBaseline)
  double boat_baseline_limit = 0.5;  ///< boat: the hand-coded controller's thrust limit (BoatBaseline)
  double mirror = 0.0;     ///< chance that a replay is mirrored (tasks with a symmetry)
  long passive_steps = 0;  ///< the baseline drives this many steps while the learner learns (§2.4.2)
  Delays delays;           ///< sensing and actuation delays of every task's plant
};

class TaskSpec {
 public:
  virtual ~TaskSpec() = default;
  virtual std::string_view name() const noexcept = 0;
  virtual int state_size() const noexcept = 0;
  virtual int action_size() const noexcept = 0;
  virtual std::string score_name() const = 0;
  /// How the score is computed, in words, for these options.
  virtual std::string score_detail(const SimOptions& options) const = 0;
  /// What RunResult::series holds.
  virtual std::string series_name() const = 0;
  virtual bool lower_is_better() const noexcept = 0;
  /// Progress units (targets, attempts, blocks) of one run, and their name.
  virtual int units(const SimOptions& options) const noexcept = 0;
  virtual std::string unit_name() const = 0;
  /// The hand-coded controller, as the options tune it.
  virtual std::unique_ptr<Controller> baseline(const SimOptions& options) const = 0;
  /// Columns of the per-step trace (trajectory) rows `run` emits.
  virtual std::string trace_columns() const = 0;
  virtual RunResult run(Controller& controller, const SimOptions& options, std::uint64_t seed,
                        const Progress& progress = {}, const Trace& trace = {}) const = 0;
  /// The plant's mirror image (§2.4.1), for `--mirror`.
  virtual RandomlyApplied::Function mirror() const noexcept = 0;
  /// Phantom targets (§3.4.2) for `--phantom`; nullptr for a task without a target.
  virtual std::unique_ptr<ReplayTransform> phantom_targets(const SimOptions& options) const {
    (void)options;
    return nullptr;
  }

  /// The replay transforms these options ask for; nullptr when none.
  std::unique_ptr<TransformChain> transforms(const SimOptions& options) const;
  /// Empty when the options make sense for this task, else what is wrong.
  std::string check(const SimOptions& options) const;

 protected:
  /// The task's own option checks (after the shared ones).
  virtual std::string check_task(const SimOptions& options) const = 0;
};

/// The task called `name`, or nullptr.
const TaskSpec* find_task(std::string_view name) noexcept;
/// Names of every task this build has.
std::vector<std::string_view> task_names();

/// Passive-then-active learning (§2.4.2, learning from other controllers):
/// `teacher` drives the first `passive_steps` steps while `learner` learns
/// from the actions actually taken; then the learner drives. A teacher that
/// never varies its action teaches nothing about other actions, so with
/// probability `exploration` a passive step takes a uniformly random action
/// instead (the learner's own exploration rule, §3.4).
class PassiveThenActive final : public Controller {
 public:
  PassiveThenActive(Controller& teacher, Controller& learner, long passive_steps,
                    double exploration = 0.0, std::uint64_t seed = 1)
      : teacher_(teacher), learner_(learner), passive_steps_(passive_steps),
        exploration_(exploration), rng_(seed) {}
  void act(std::span<const double> state, std::span<double> action) override;
  void observe(std::span<const double> state, std::span<const double> action,
               std::span<const double> next_state, const StepResult& result,
               bool state_valid) override;
  void observe_vetoed(std::span<const double> state, std::span<const double> proposed,
                      std::span<const double> actual, std::span<const double> next_state,
                      const StepResult& result, double proposed_reward, bool state_valid) override;
  /// The learner is evaluated: it acts (greedily) and nothing is learned.
  void set_evaluating(bool on) override;
  bool passive() const noexcept { return steps_ < passive_steps_; }

 private:
  Controller& teacher_;
  Controller& learner_;
  long passive_steps_;
  double exploration_;
  Rng rng_;
  long steps_ = 0;
  bool evaluating_ = false;
};

}  // namespace wirefit::sim
