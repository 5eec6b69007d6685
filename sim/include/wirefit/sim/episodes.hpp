#pragma once
/// @file
/// The protocol of episodic tasks beyond the thesis (the pendulum, the
/// reacher, the mountain car, the swing-up): training for a number of steps
/// in episodes of at most a fixed length from random starts, learning on;
/// then fresh episodes acting greedily, learning off. RunResult::series =
/// each training episode's return; score = the mean evaluation return
/// (higher is better).

#include <functional>
#include <span>

#include "wirefit/sim/delayed_plant.hpp"
#include "wirefit/sim/protocol.hpp"

namespace wirefit::sim {

struct EpisodeProtocol {
  long train_steps = 20000;
  int episode_steps = 200;
  int evaluation_episodes = 10;
  /// A terminal transition ends its episode (the mountain car's flag). A new
  /// training episode starts while its whole length fits in what is left of
  /// `train_steps`; the metrics count the episodes that ended terminal, in
  /// training and in evaluation, and the first training episode that did.
  bool end_at_terminal = false;
  bool realtime = false;
  /// With `realtime`: steps per second of wall-clock time (0: the plant's own rate).
  double control_hz = 0.0;
  Delays delays;
};

/// Runs `protocol` on `plant`, whose `begin_episode` starts each new episode
/// (after the first, which `reset(seed)` starts); `trace_row(episode)` writes
/// one trace row after each step when `trace` is set.
RunResult run_episodes(Task& plant, const std::function<void()>& begin_episode, Controller& controller,
                       const EpisodeProtocol& protocol, std::uint64_t seed, const Progress& progress,
                       const Trace& trace, const std::function<void(int episode, const Trace&)>& trace_row);

}  // namespace wirefit::sim
