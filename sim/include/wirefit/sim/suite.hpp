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
#include "wirefit/sim/pendulum.hpp"
#include "wirefit/sim/reacher.hpp"
#include "wirefit/sim/mountain_car.hpp"
#include "wirefit/sim/swingup.hpp"
#include "wirefit/sim/hydra.hpp"
#include "wirefit/sim/nomad_protocol.hpp"
#include "wirefit/sim/track1d.hpp"
#include "wirefit/client.hpp"

namespace wirefit::sim {

/// Every protocol's options plus the off-policy techniques.
struct SimOptions {
  bool realtime = false;
  BoatProtocol boat;
  CartPoleProtocol cartpole;
  PendulumProtocol pendulum;
  ReacherProtocol reacher;
  MountainCarProtocol mountaincar;
  SwingUpProtocol swingup;
  TrackProtocol track;
  NomadProtocol nomad;     ///< nomad-wander, nomad-servo, nomad-forage
  double nomad_max_change = 0.1;  ///< nomad: the client's acceleration filter (§5.4), command units per action
  HydraProtocol hydra;     ///< hydra: the head, its configuration, training and evaluation
  int hydra_camera_delay = 1;  ///< hydra: actions by which the camera lags the joint encoders
  double phantom = 0.0;    ///< boat: chance that a replay uses a phantom target (1 = only phantoms)
  double boat_baseline_gain = 1.0;   ///< boat: the hand-coded controller's gain scale (BoatBaseline)
  double boat_baseline_limit = 0.5;  ///< boat: the hand-coded controller's thrust limit (BoatBaseline)
  double mirror = 0.0;     ///< chance that a replay is mirrored (tasks with a symmetry)
  long passive_steps = 0;  ///< the baseline drives this many steps while the learner learns (§2.4.2)
  Delays delays;           ///< sensing and actuation delays of every task's plant
};

/// How a task wants its learner's client set up on the robot side.
struct LearnerSetup {
  ActionFilter filter;              ///< §5.4: action limits and acceleration filter
  SanityLimits limits;              ///< §6.7.1: the state's sanity limits (before any pending commands)
  ExplorationKind exploration = ExplorationKind::uniform;  ///< unless --exploration-kind says otherwise
};

class TaskSpec {
 public:
  virtual ~TaskSpec() = default;
  virtual std::string_view name() const noexcept = 0;
  /// Behaviours that learn, each with its own learner (the Nomad's foraging has two, Fig 6.3).
  virtual int learners() const noexcept { return 1; }
  /// A learner's behaviour, as files and JSON name it.
  virtual std::string learner_name(int learner) const { return (void)learner, std::string(name()); }
  virtual int state_size(int learner) const noexcept = 0;
  int state_size() const noexcept { return state_size(0); }
  virtual int action_size() const noexcept = 0;
  /// The sizes for these options (the head's depend on its configuration). Default: the fixed ones.
  virtual int state_size(const SimOptions& options, int learner) const {
    return (void)options, state_size(learner);
  }
  virtual int action_size(const SimOptions& options) const { return (void)options, action_size(); }
  virtual std::string score_name() const = 0;
  /// How the score is computed, in words, for these options.
  virtual std::string score_detail(const SimOptions& options) const = 0;
  /// What RunResult::series holds.
  virtual std::string series_name() const = 0;
  virtual bool lower_is_better() const noexcept = 0;
  /// Progress units (targets, attempts, blocks) of one run, and their name.
  virtual int units(const SimOptions& options) const noexcept = 0;
  virtual std::string unit_name() const = 0;
  /// The hand-coded controller of a learner's behaviour, as the options tune it.
  virtual std::unique_ptr<Controller> baseline(const SimOptions& options, int learner) const = 0;
  std::unique_ptr<Controller> baseline(const SimOptions& options) const { return baseline(options, 0); }
  /// Columns of the per-step trace (trajectory) rows `run` emits.
  virtual std::string trace_columns() const = 0;
  /// One run with one controller per learner.
  virtual RunResult run(std::span<Controller* const> controllers, const SimOptions& options,
                        std::uint64_t seed, const Progress& progress = {}, const Trace& trace = {}) const = 0;
  RunResult run(Controller& controller, const SimOptions& options, std::uint64_t seed,
                const Progress& progress = {}, const Trace& trace = {}) const {
    Controller* const one[1] = {&controller};
    return run(one, options, seed, progress, trace);
  }
  /// The plant's mirror image for a learner (§2.4.1), for `--mirror`.
  virtual RandomlyApplied::Function mirror(int learner) const noexcept = 0;
  /// Phantom targets (§3.4.2) for `--phantom`; nullptr for a task without a target.
  virtual std::unique_ptr<ReplayTransform> phantom_targets(const SimOptions& options) const {
    (void)options;
    return nullptr;
  }
  /// The robot-side set-up of a learner's client. Default: none.
  virtual LearnerSetup learner_setup(const SimOptions& options, int learner) const {
    (void)options, (void)learner;
    return {};
  }

  /// The replay transforms these options ask for, for a learner; nullptr when none.
  std::unique_ptr<TransformChain> transforms(const SimOptions& options, int learner = 0) const;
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
  std::span<const double> filtered_proposal() const noexcept override {
    return passive() && !evaluating_ ? std::span<const double>{} : learner_.filtered_proposal();
  }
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
