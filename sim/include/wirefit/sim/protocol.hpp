#pragma once
/// @file
/// What every evaluation protocol shares: the result of a run, progress and
/// trace callbacks, and the bookkeeping of the control loop.

#include <chrono>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "wirefit/common/statistics.hpp"
#include "wirefit/sim/control_loop.hpp"
#include "wirefit/sim/delayed_plant.hpp"
#include "wirefit/sim/plant.hpp"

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

/// Fill the bookkeeping fields of `run` (steps, invalid, irrelevant,
/// terminal, vetoed) from a loop's counts, for behaviour `behaviour`.
inline void account(const ControlLoop::Counts& c, RunResult& run, int behaviour = 0) {
  const auto b = static_cast<std::size_t>(behaviour);
  run.steps = c.steps;
  run.invalid = c.invalid.at(b);
  run.irrelevant = c.irrelevant.at(b);
  run.terminal = c.terminal.at(b);
  run.vetoed = c.vetoed;
}

}  // namespace wirefit::sim
