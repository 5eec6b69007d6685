#include "wirefit/sim/boat_protocol.hpp"

namespace wirefit::sim {

RunResult run_boat_protocol(Controller& controller, const BoatProtocol& protocol,
                            std::uint64_t seed, const Progress& progress, const BoatTrace& trace) {
  BoatTask plant(protocol.steps_per_target, protocol.integration);
  DelayedPlant task(plant, protocol.delays);
  task.reset(seed);
  ControlLoop loop(task, controller, protocol.realtime);
  RunResult run;
  run.series.assign(static_cast<std::size_t>(protocol.targets), 0.0);
  const long steps = static_cast<long>(protocol.targets) * protocol.steps_per_target;
  // What the learner optimises, over the scored targets: Eq 3.8's reward and the thrust it spends.
  double scored_reward = 0.0, scored_energy = 0.0;
  long scored_steps = 0;
  for (long step = 0; step < steps; ++step) {
    loop.step();
    const StepResult& result = loop.result();  // the reward as the learner receives it
    const int target = plant.last_target();
    run.series[static_cast<std::size_t>(target)] += plant.last_distance();
    if (target + 1 >= protocol.score_from && target + 1 <= protocol.score_to) {
      const BoatState& b = plant.physical();
      scored_reward += result.reward;
      scored_energy += b.last_a * b.last_a + b.last_b * b.last_b;
      ++scored_steps;
    }
    if (trace) trace(target, plant.physical());
    if ((step + 1) % protocol.steps_per_target == 0 && progress) {
      progress(static_cast<int>((step + 1) / protocol.steps_per_target), protocol.targets);
    }
  }
  for (double& s : run.series) s /= protocol.steps_per_target;
  account(loop.counts(), run);
  run.score = mean_of(run.series, static_cast<std::size_t>(protocol.score_from - 1),
                      static_cast<std::size_t>(protocol.score_to));
  const double n = scored_steps > 0 ? static_cast<double>(scored_steps) : 1.0;
  run.metrics = {{"scored_reward", scored_reward / n}, {"scored_thrust_energy", scored_energy / n}};
  return run;
}

}  // namespace wirefit::sim
