#pragma once
/// @file
/// What every evaluation protocol shares: the result of a run and the control
/// step of Fig 3.7 (measure, act, apply for one control period, measure
/// again, hand the experience to the controller).

#include <chrono>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "wirefit/common/statistics.hpp"
#include "wirefit/sim/behaviours.hpp"
#include "wirefit/sim/delayed_task.hpp"
#include "wirefit/sim/task.hpp"

namespace wirefit::sim {

/// One run of a task's evaluation protocol.
struct RunResult {
  double score = 0.0;          ///< the protocol's score (see the task's score name)
  std::vector<double> series;  ///< one figure per target, attempt or segment, in order
  /// Task-specific figures (for example the first attempt that balanced the pole).
  std::vector<std::pair<std::string, double>> metrics;
  std::uint64_t steps = 0;      ///< control steps taken
  std::uint64_t invalid = 0;    ///< steps whose state was flagged invalid
  std::uint64_t irrelevant = 0; ///< transitions flagged irrelevant
  std::uint64_t terminal = 0;   ///< transitions into a terminating state
  std::uint64_t vetoed = 0;     ///< steps whose proposed action the plant vetoed (§5.4)
};

/// Called as a protocol advances with (units done, units in all), where a unit
/// is the protocol's natural segment (target, attempt, stretch of steps).
using Progress = std::function<void(int, int)>;
/// One row of a run's per-step trace (see TaskSpec::trace_columns).
using Trace = std::function<void(std::span<const double> row)>;

/// The loop of Fig 3.7 for one task and one controller, paced at the task's
/// control period when `realtime`: a `BehaviourLoop` with one behaviour. A
/// step the plant vetoes executes the plant's actual action and is observed
/// with `Controller::observe_vetoed`.
class ControlLoop {
 public:
  ControlLoop(Task& task, Controller& controller, bool realtime);
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  /// One control step; the controller observes the transition it caused.
  StepResult step();

  /// Fill the bookkeeping fields of `run` (steps, invalid, irrelevant, terminal, vetoed).
  void account(RunResult& run) const noexcept;

 private:
  SingleBehaviour plant_;
  BehaviourLoop loop_;
};

}  // namespace wirefit::sim
