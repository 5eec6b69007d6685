#pragma once
/// @file
/// How thinking is configured (ThinkEngine, ThreadedLearner, a client's
/// in-process think thread), in a header of its own so that the client's
/// public header needs nothing of the learner.

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace wirefit {

/// How a replay buffer gets its memory. `eager` allocates the whole
/// capacity at construction, so that adding never allocates (a learner on
/// the robot's real-time path); `lazy` starts small and doubles while it
/// fills, so that memory follows the experiences stored (a think server's
/// sessions, whose capacity a client chooses).
enum class ReplayGrowth : std::uint8_t { eager, lazy };

/// The scheduling priority of a thread that thinks. `idle` (SCHED_IDLE)
/// takes only a robot's spare cycles, so acting and I/O are never delayed by
/// thinking (§5.2); `normal` shares the processor fairly, as a lockstep run
/// or a dedicated think server wants, since an idle thinker gets almost no
/// time while any other process runs.
enum class ThinkPriority : std::uint8_t { idle, normal };
/// "idle" or "normal".
std::string_view think_priority_name(ThinkPriority priority) noexcept;
/// Parse "idle" or "normal"; false (and `out` unchanged) otherwise.
bool parse_think_priority(std::string_view text, ThinkPriority& out) noexcept;

/// How an engine thinks.
struct ThinkOptions {
  int think_batch = 20;       ///< replays per round, between checks of the queue
  int publish_every = 200;    ///< replays between weight publications (at least 1)
  /// Replays allowed per stored experience: the thinking budget. By default
  /// (`parameters_thinks`) the learner's `thinks`, the thesis's thinks per
  /// action (§4.4): a real-time learner then thinks at most as much per
  /// experience as a lockstep one, however fast its processor, and a
  /// lockstep run (which waits for the budget to be spent) thinks exactly
  /// that. `unlimited` thinks as fast as the engine is stepped; 0 never thinks.
  int thinks_per_experience = parameters_thinks;
  static constexpr int unlimited = -1;
  static constexpr int parameters_thinks = -2;
  /// In real time, replays per second at most besides the budget (0: no
  /// such cap), for a robot whose processor has other work: the thread
  /// that thinks holds back (ReplayRate). A lockstep wait ignores it.
  double max_replays_per_second = 0.0;
  bool budgeted() const noexcept { return thinks_per_experience != unlimited; }
  /// How the replay buffer gets its memory: eager by default (storing never
  /// allocates); a think server's sessions grow theirs lazily.
  ReplayGrowth replay_growth = ReplayGrowth::eager;
  /// Score every experience as it is stored, before it is trained on
  /// (Learner::error_of), for ThinkEngine::fresh_error: two more forward
  /// passes per experience. A think server's sessions do, for their quality
  /// figure (PROTOCOL.md §4).
  bool score_fresh = false;
};

/// Options of the think thread: how its engine thinks (ThinkOptions), plus
/// the queue and the thread's priority.
struct ThreadedOptions : ThinkOptions {
  static constexpr int unlimited_thinks = unlimited;
  std::size_t queue_capacity = 4096;   ///< experiences waiting for the think thread
  /// `idle` for a robot's spare cycles (the default); a lockstep run thinks
  /// on the calling thread in `wait_until_thought` whatever this is.
  ThinkPriority priority = ThinkPriority::idle;
};

}  // namespace wirefit
