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
  // Without terminals exactly train_steps / episode_steps training episodes (at least one).
  const int most_episodes = static_cast<int>(std::max<long>(1, protocol.train_steps / protocol.episode_steps));
  const int expected = most_episodes + protocol.evaluation_episodes;
  long trained = 0;
  int training_episodes = 0, evaluation = 0, training_terminals = 0, evaluation_terminals = 0;
  int first_terminal = 0;
  double evaluated = 0.0;
  for (int episode = 0; evaluation < protocol.evaluation_episodes; ++episode) {
    const bool evaluating = training_episodes >= most_episodes ||
                            (training_episodes > 0 && trained + protocol.episode_steps > protocol.train_steps);
    if (evaluating && evaluation == 0) controller.set_evaluating(true);
    double episode_return = 0.0;
    bool ended = false;
    for (int step = 0; step < protocol.episode_steps && !ended; ++step) {
      loop.step();
      episode_return += loop.result().reward;
      ended = protocol.end_at_terminal && loop.result().terminal;
      if (!evaluating) ++trained;
      if (trace) trace_row(episode + 1, trace);
    }
    if (evaluating) {
      evaluated += episode_return;
      ++evaluation;
      evaluation_terminals += ended ? 1 : 0;
    } else {
      run.series.push_back(episode_return);
      ++training_episodes;
      if (ended && ++training_terminals == 1) first_terminal = training_episodes;
    }
    begin_episode();
    task.restart();
    if (progress) progress(std::min(episode + 1, expected), expected);
  }
  controller.set_evaluating(false);
  account(loop.counts(), run);
  run.score = evaluated / std::max(1, protocol.evaluation_episodes);
  const std::size_t n = run.series.size();
  run.metrics = {{"training_episodes", static_cast<double>(n)},
                 {"last_10_training_return", mean_of(run.series, n > 10 ? n - 10 : 0, n)},
                 {"evaluation_episodes", protocol.evaluation_episodes}};
  if (protocol.end_at_terminal) {
    run.metrics.push_back({"training_terminal_episodes", training_terminals});
    run.metrics.push_back({"first_terminal_episode", first_terminal});  // 0: none
    run.metrics.push_back({"evaluation_terminal_episodes", evaluation_terminals});
  }
  return run;
}

}  // namespace wirefit::sim
