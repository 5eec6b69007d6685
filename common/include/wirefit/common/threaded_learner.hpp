#pragma once
/// @file
/// act-learn-think-MT (§5.2, Fig 5.5): thinking runs in its own lower-priority
/// thread; `act` and `learn` never wait for it. The act thread reads weights
/// through a wait-free mailbox and hands experiences over through a
/// drop-oldest queue; the think thread owns the learner and the replay buffer.
///
/// The experience sink and the weight mailbox are also the seam of the
/// client/server form: a client replaces the local think thread by a
/// transport that ships experiences out and writes received weights into
/// the same mailbox.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <span>

#include "wirefit/common/actor.hpp"
#include "wirefit/common/experience_queue.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/common/think_engine.hpp"
#include "wirefit/common/weight_mailbox.hpp"
#include "wirefit/common/workers.hpp"

namespace wirefit {

/// The seed of the act side's exploration when acting and learning are
/// split (ThreadedLearner, and a remote wirefit::Client, which must explore
/// exactly as the in-process learner does).
constexpr std::uint64_t split_actor_seed(const LearnerParameters& parameters) noexcept {
  return parameters.seed ^ 0x452821e638d01377ULL;
}

/// Counters of a threaded learner, readable from any thread: the think
/// engine's (stored, replays, resets, queue drops, …) and the act side's.
struct ThreadedCounters : ThinkCounters {
  std::uint64_t acts = 0;
  std::uint64_t learned = 0;           ///< experiences accepted by `learn`
  std::array<std::uint64_t, status_count> rejected{};  ///< refused by `learn`, by Status
  std::uint64_t published = 0;         ///< weight sets published by the think side
  std::uint64_t swapped_in = 0;        ///< weight sets taken by the act thread
  /// Steady-clock time (ns since its epoch) of the latest publish; 0 before any.
  std::int64_t published_at_ns = 0;
};

/// act-learn-think-MT (Fig 5.5): `act` on the caller's thread, `learn`
/// checks and queues, a think thread of its own replays and publishes.
class ThreadedLearner final {
 public:
  /// Throws std::invalid_argument on bad sizes or parameters.
  ThreadedLearner(int state_size, int action_size, const LearnerParameters& parameters = {},
                  const ThreadedOptions& options = {});
  ~ThreadedLearner();
  ThreadedLearner(const ThreadedLearner&) = delete;
  ThreadedLearner& operator=(const ThreadedLearner&) = delete;

  /// Start and stop the think thread (Fig 5.5 startThinking). Idempotent.
  void start();
  void stop();

  /// Act on the newest published weights. Real-time safe; never waits.
  /// Divergence (§7.6.2) is watched by the think side, on the states acted
  /// in, as a think server does.
  Status act(std::span<const double> state, std::span<double> action,
             ActResult* result = nullptr) noexcept;
  /// The greedy action (no exploration) on the newest published weights,
  /// for evaluating the learned policy. Same thread as `act`; real-time safe.
  Status greedy(std::span<const double> state, std::span<double> action,
                ActResult* result = nullptr) noexcept;
  /// Check and queue an experience. Real-time safe; never waits. Refusals are
  /// counted by reason; a full queue drops its oldest (counted).
  Status learn(const ExperienceView& experience) noexcept;
  /// Check several experiences and queue all of them together, or, when one
  /// is refused, none (that one is counted; its status is returned). The
  /// think thread takes them in one go, so what it learns does not depend on
  /// timing. Real-time safe.
  Status learn_all(std::span<const ExperienceView> experiences) noexcept;

  /// Lockstep (budgeted): do every replay the budget allows on the calling
  /// thread (or wait while the think thread finishes a round), and publish
  /// the result, so that the next `act` uses weights that have thought
  /// about everything learned so far, whatever the scheduling. For
  /// simulations that want the thesis's fixed thinks per action; never call
  /// it in a real-time loop. Returns false if the thread is not running.
  bool wait_until_thought();

  /// Snapshot of the think side's learner (takes the think lock briefly).
  Snapshot snapshot();
  /// Load weights into the think side and publish them.
  SnapshotError restore(const Snapshot& snapshot);
  /// Load `experience` into the replay buffer directly (passive learning:
  /// experiences another controller produced, §2.4.2).
  Status preload(const ExperienceView& experience);
  /// Rewrite replays on the think side (Learner::set_replay_transform). Not owned.
  void set_replay_transform(const ReplayTransform* transform);

  ThreadedCounters counters() const noexcept;
  Actor& actor() noexcept { return actor_; }
  int state_size() const noexcept { return state_size_; }
  int action_size() const noexcept { return action_size_; }

 private:
  void think_loop();
  void publish_locked() noexcept;  // with learner_mutex_ held

  int state_size_;
  int action_size_;
  ThreadedOptions options_;
  std::mutex learner_mutex_;      // guards the engine's consumer side
  ThinkEngine engine_;
  ReplayRate rate_;               // think-thread-owned
  WeightMailbox mailbox_;
  std::atomic<std::int64_t> published_at_ns_{0};
  Actor actor_;                   // act-thread-owned

  std::mutex wake_mutex_;
  std::condition_variable wake_;
  Workers workers_;  // the think thread; last, so that it stops before the rest goes
  std::atomic<std::uint64_t> acts_{0};
  std::atomic<std::uint64_t> learned_{0};
  std::array<std::atomic<std::uint64_t>, status_count> rejected_{};
};

}  // namespace wirefit
