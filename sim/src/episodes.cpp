#include "wirefit/sim/episodes.hpp"

#include <algorithm>

#include "wirefit/sim/control_loop.hpp"

namespace wirefit::sim {

RunResult run_episodes(Task& plant, const std::function<void()>& begin_episode, Controller& controller,
                       const EpisodeProtocol& protocol, std::uint64_t seed, const Progress& progress,
                       const Trace& trace, const std::function<void(int episode, const Trace&)>& trace_row) {
  DelayedPlant task(plant, protocol.delays);
  task.reset(seed);
  ControlLoop loop(task, controller, protocol.realtime);
  if (protocol.control_hz > 0.0) loop.set_pace(1.0 / protocol.control_hz);
  RunResult run;
  const int training_episodes = static_cast<int>(std::max<long>(1, protocol.train_steps / protocol.episode_steps));
  const int episodes = training_episodes + protocol.evaluation_episodes;
  double evaluated = 0.0;
  for (int episode = 0; episode < episodes; ++episode) {
    const bool evaluating = episode >= training_episodes;
    if (episode == training_episodes) controller.set_evaluating(true);
    double episode_return = 0.0;
    for (int step = 0; step < protocol.episode_steps; ++step) {
      loop.step();
      episode_return += loop.result().reward;
      if (trace) trace_row(episode + 1, trace);
    }
    if (evaluating) {
      evaluated += episode_return;
    } else {
      run.series.push_back(episode_return);
    }
    begin_episode();
    task.restart();
    if (progress) progress(episode + 1, episodes);
  }
  controller.set_evaluating(false);
  account(loop.counts(), run);
  run.score = evaluated / std::max(1, protocol.evaluation_episodes);
  const std::size_t n = run.series.size();
  run.metrics = {{"training_episodes", static_cast<double>(n)},
                 {"last_10_training_return", mean_of(run.series, n > 10 ? n - 10 : 0, n)},
                 {"evaluation_episodes", protocol.evaluation_episodes}};
  return run;
}

}  // namespace wirefit::sim
