#include "wirefit/sim/protocol.hpp"

#include <thread>

namespace wirefit::sim {

ControlLoop::ControlLoop(Task& task, Controller& controller, bool realtime)
    : task_(task),
      controller_(controller),
      realtime_(realtime),
      period_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(task.control_period()))),
      start_(std::chrono::steady_clock::now()),
      state_(static_cast<std::size_t>(task.state_size())),
      action_(static_cast<std::size_t>(task.action_size())) {}

StepResult ControlLoop::step() {
  if (realtime_) std::this_thread::sleep_until(start_ + static_cast<long>(steps_) * period_);
  // Fig 3.7: measure, act, wait for the tick, measure again, store the experience.
  const auto observed = task_.state();
  state_.assign(observed.begin(), observed.end());
  const bool valid = task_.state_valid();
  controller_.act(task_, action_);
  const StepResult result = task_.step(action_);
  ++steps_;
  if (!valid) ++invalid_;
  if (result.irrelevant) ++irrelevant_;
  if (result.terminal) ++terminal_;
  controller_.observe(state_, action_, task_.state(), result, valid);
  return result;
}

void ControlLoop::account(RunResult& run) const noexcept {
  run.steps = steps_;
  run.invalid = invalid_;
  run.irrelevant = irrelevant_;
  run.terminal = terminal_;
}

}  // namespace wirefit::sim
