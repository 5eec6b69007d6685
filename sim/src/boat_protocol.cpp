#include "wirefit/sim/boat_protocol.hpp"

#include <chrono>
#include <thread>
#include <vector>

namespace wirefit::sim {

BoatRun run_boat_protocol(Controller& controller, const BoatProtocol& protocol,
                          std::uint64_t seed, const Progress& progress, const BoatTrace& trace) {
  BoatTask task(protocol.steps_per_target);
  task.reset(seed);
  BoatRun run;
  run.target_scores.assign(static_cast<std::size_t>(protocol.targets), 0.0);
  std::vector<double> state(BoatTask::kStateSize), action(2);
  const int steps = protocol.targets * protocol.steps_per_target;
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(task.control_period()));
  const auto start = std::chrono::steady_clock::now();
  for (int step = 0; step < steps; ++step) {
    if (protocol.realtime) std::this_thread::sleep_until(start + step * period);
    // Fig 3.7: measure, act, wait for the tick, measure again, store the experience.
    const auto observed = task.state();
    state.assign(observed.begin(), observed.end());
    const bool valid = task.state_valid();
    controller.act(task, action);
    const StepResult result = task.step(action);
    run.target_scores[static_cast<std::size_t>(task.last_target())] += task.last_distance();
    if (trace) trace(task.last_target(), task.physical());
    if (result.irrelevant) ++run.irrelevant;
    if (!valid) ++run.invalid;
    controller.observe(state, action, task.state(), result, valid);
    if (result.irrelevant && progress) progress(task.last_target() + 1, protocol.targets);
  }
  for (double& s : run.target_scores) s /= protocol.steps_per_target;
  double sum = 0.0;
  for (int t = protocol.score_from; t <= protocol.score_to; ++t) {
    sum += run.target_scores[static_cast<std::size_t>(t - 1)];
  }
  run.score = sum / (protocol.score_to - protocol.score_from + 1);
  return run;
}

}  // namespace wirefit::sim
