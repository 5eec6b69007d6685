#include "wirefit/sim/boat_protocol.hpp"

namespace wirefit::sim {

RunResult run_boat_protocol(Controller& controller, const BoatProtocol& protocol,
                            std::uint64_t seed, const Progress& progress, const BoatTrace& trace) {
  BoatTask task(protocol.steps_per_target);
  task.reset(seed);
  ControlLoop loop(task, controller, protocol.realtime);
  RunResult run;
  run.series.assign(static_cast<std::size_t>(protocol.targets), 0.0);
  const long steps = static_cast<long>(protocol.targets) * protocol.steps_per_target;
  for (long step = 0; step < steps; ++step) {
    const StepResult result = loop.step();
    run.series[static_cast<std::size_t>(task.last_target())] += task.last_distance();
    if (trace) trace(task.last_target(), task.physical());
    if (result.irrelevant && progress) progress(task.last_target() + 1, protocol.targets);
  }
  for (double& s : run.series) s /= protocol.steps_per_target;
  loop.account(run);
  run.score = mean_of(run.series, static_cast<std::size_t>(protocol.score_from - 1),
                      static_cast<std::size_t>(protocol.score_to));
  return run;
}

}  // namespace wirefit::sim
