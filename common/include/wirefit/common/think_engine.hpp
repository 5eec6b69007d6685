#pragma once
/// @file
/// The think side of act-learn-think (§5.2-5.3, Figs 5.5 and 5.6), one
/// engine for every place that thinks: the in-process think thread
/// (`ThreadedLearner`) and each session of a think server run this same
/// code, so "the same scores through a server as in process" holds by
/// construction.
///
/// One round (`step`) is: drain the experience queue; for each experience,
/// watch for divergence on the state it was acted in (§7.6.2), store it
/// (Fig 3.7 step i) and add its thinks to the budget; then replay one batch
/// (Figs 3.8, 3.9) within the budget; then check that every weight is
/// finite (else put back the last round's, counted); then say whether the
/// weights are due to be published. What the engine learns depends only on the order of the
/// experiences it is given and on how many replays its budget allows, never
/// on which thread runs a round or when.
///
/// Threads: the producer (`submit`, `submit_all`) and the consumer (every
/// other call) may be different threads; each side must be called by one
/// thread at a time (callers lock). `counters` may be read from any thread.

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>
#include <thread>
#include <vector>

#include "wirefit/common/divergence.hpp"
#include "wirefit/common/experience_queue.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/common/think_options.hpp"

namespace wirefit {

/// Give `thread` this priority (ThinkPriority, think_options.hpp); false if the system refused.
bool set_think_priority(std::thread& thread, ThinkPriority priority) noexcept;

/// The think side's counts: one record for the in-process learner and for
/// every server session.
struct ThinkCounters {
  std::uint64_t stored = 0;              ///< experiences stored in the replay buffer
  std::uint64_t replay_overwritten = 0;  ///< oldest overwritten because the buffer was full
  std::array<std::uint64_t, status_count> refused{};  ///< refused by the learner's checks, by Status
  std::uint64_t queue_dropped = 0;       ///< dropped because the queue was full
  std::uint64_t replays = 0;             ///< experiences trained on
  std::uint64_t budget = 0;              ///< replays allowed so far (budgeted)
  std::uint64_t divergence_resets = 0;   ///< weight resets after detected divergence (§7.6.2)
  /// Rounds whose training left a weight NaN or infinite; the weights were
  /// put back as the last finite round left them, so no non-finite weight is
  /// ever acted on, published or saved.
  std::uint64_t nonfinite_restores = 0;
  std::uint64_t rewards_saturated = 0;   ///< LearnerCounters::rewards_saturated
  std::uint64_t inputs_outside = 0;      ///< LearnerCounters::inputs_outside
  std::uint64_t scaling_widened = 0;     ///< LearnerCounters::scaling_widened
  /// The last divergence reset's chosen value and the limit it was above (NaN before any).
  double divergence_value = std::numeric_limits<double>::quiet_NaN();
  double divergence_limit = std::numeric_limits<double>::quiet_NaN();
  /// Algorithm::modern: minibatch updates done, and those skipped because a
  /// network's gradient was not finite (LearnerCounters::updates, updates_skipped).
  std::uint64_t updates = 0;
  std::uint64_t updates_skipped = 0;
  std::uint64_t replay_bytes = 0;        ///< memory the replay buffer holds now
};

/// What one of the learner's counters is, for whoever reports it.
struct CounterInfo {
  /// Its one name: the JSON key in wirefit-sim's summary and the server's
  /// /status, and `wirefit_session_<name>_total` (a gauge: without _total)
  /// in /metrics.
  const char* name;
  bool gauge;        ///< a level that may fall (NaN: not known yet), not a running count
  const char* help;  ///< one line, as /metrics gives it
};

/// The learner's counters that every report carries (the server's /status
/// and /metrics, ClientStats, wirefit-sim's summary), in one list, as
/// for_each_recorded_parameter lists the parameters: `f(info, field...)` is
/// called once per counter with that field of each of `c...` (one record to
/// read it, two to copy it). ThinkCounters and ClientStats both have every
/// field.
template <class F, class... C>
constexpr void for_each_learner_counter(F&& f, C&... c) {
  f(CounterInfo{"stored", false, "experiences stored in the replay buffer"}, c.stored...);
  f(CounterInfo{"replay_overwritten", false, "stored experiences overwritten, oldest first, by a full replay buffer"},
    c.replay_overwritten...);
  f(CounterInfo{"replays", false, "experience replays (think steps)"}, c.replays...);
  f(CounterInfo{"queue_dropped", false, "experiences dropped from a full queue"}, c.queue_dropped...);
  f(CounterInfo{"divergence_resets", false, "weight resets after divergence (section 7.6.2)"}, c.divergence_resets...);
  f(CounterInfo{"nonfinite_restores", false,
                "training rounds that left a weight non-finite, undone (nothing non-finite is published)"},
    c.nonfinite_restores...);
  f(CounterInfo{"updates", false, "the modern learner's minibatch updates (0 for the thesis's learner)"}, c.updates...);
  f(CounterInfo{"updates_skipped", false,
                "the modern learner's network updates skipped because the gradient was not finite"},
    c.updates_skipped...);
  f(CounterInfo{"rewards_saturated", false, "stored experiences whose reward the transform (Eq 3.6) saturates, |r| > 2"},
    c.rewards_saturated...);
  f(CounterInfo{"inputs_outside", false, "stored experiences with a state component beyond +-2 under the scaling in use"},
    c.inputs_outside...);
  f(CounterInfo{"scaling_widened", false, "times a following scaling (ScalingMode::following) widened"},
    c.scaling_widened...);
  f(CounterInfo{"divergence_value", true,
                "the chosen-action value that completed the last divergent run (NaN before any reset)"},
    c.divergence_value...);
  f(CounterInfo{"divergence_limit", true,
                "the limit that value was above (the threshold, or the one the rewards imply)"},
    c.divergence_limit...);
}

/// The cap on replays per second of a thread that thinks in real time
/// (ThinkOptions::max_replays_per_second): a token bucket that fills at the
/// rate and holds at most a tenth of a second's worth, so that a pause is
/// not made up by a burst. Time comes from the caller.
class ReplayRate {
 public:
  using Clock = std::chrono::steady_clock;
  explicit ReplayRate(double per_second, Clock::time_point start = Clock::now()) noexcept
      : rate_(per_second), last_(start) {}
  /// Replays allowed now (the largest int without a cap).
  int allowance(Clock::time_point now) noexcept;
  /// `replays` were done.
  void spent(std::uint64_t replays) noexcept { tokens_ -= static_cast<double>(replays); }
  bool capped() const noexcept { return rate_ > 0.0; }

 private:
  double rate_;
  double tokens_ = 0.0;
  Clock::time_point last_;
};

class ThinkEngine {
 public:
  /// Throws std::invalid_argument on bad sizes or parameters.
  ThinkEngine(int state_size, int action_size, const LearnerParameters& parameters,
              const ThinkOptions& options, std::size_t queue_capacity);

  // ---- producer side (real-time safe) -----------------------------------
  /// Queue a checked experience; a full queue drops its oldest (counted).
  void submit(const ExperienceView& experience) noexcept { queue_.push(experience); }
  /// Queue experiences that belong together; a round takes all or none.
  void submit_all(std::span<const ExperienceView> experiences) noexcept {
    queue_.push_all(experiences);
  }

  // ---- consumer side ----------------------------------------------------
  struct Round {
    bool worked = false;       ///< stored, reset or replayed something
    bool publish_due = false;  ///< publish the weights now (then call `published`)
  };
  /// One round: drain, divergence, store, budget, one batch of replays (of
  /// at most `allowance`, a ReplayRate's).
  Round step(int allowance = std::numeric_limits<int>::max()) noexcept;
  /// One round within `rate` at `now`: its allowance, and what the round
  /// replayed spent from it (a real-time thread's round).
  Round step(ReplayRate& rate, ReplayRate::Clock::time_point now) noexcept;
  /// Step until nothing is queued and (budgeted) the budget is spent.
  /// Returns whether the weights are due to be published.
  bool run_until_idle() noexcept;
  /// The weights were published; restarts the publication count.
  void published() noexcept {
    since_publish_ = 0;
    reset_pending_ = false;
  }
  /// Nothing queued and, when budgeted, every allowed replay done: the
  /// weights cover everything submitted so far.
  bool idle() const noexcept;
  /// Store an experience directly, bypassing the queue (passive learning,
  /// §2.4.2, and restoring a server's log); budgeted, its thinks are owed
  /// like any other's (`settle_budget` forgives them).
  Status preload(const ExperienceView& experience) noexcept;
  /// Load weights and counters from a snapshot (Learner::restore); replays
  /// still owed under the budget stay owed.
  SnapshotError restore(const Snapshot& snapshot) noexcept;
  /// Count the replays already done as budgeted (a server session restored
  /// from disk owes nothing for experiences thought about before).
  void settle_budget() noexcept;
  /// Fresh weights, experiences kept (§7.6.2); publication due.
  void reset_weights() noexcept;
  /// Population-based training: another learner's weights, learned on at
  /// `alpha` (Learner::adopt); the scores of fresh experiences, which were
  /// of the weights before, are forgotten.
  SnapshotError adopt(const Snapshot& weights, double alpha) noexcept;
  /// With ThinkOptions::score_fresh: the root mean square of the errors of
  /// the newest kFreshScores experiences (fewer at first), each scored by
  /// the weights as they were when it was stored, before any training on it:
  /// an out-of-sample figure of prediction, in the learner's scaled reward
  /// units. NaN before any is scored, and after the weights were replaced
  /// (reset, restored, adopted) until one is.
  double fresh_error() const noexcept;
  static constexpr std::size_t kFreshScores = 256;

  Learner& learner() noexcept { return learner_; }
  const Learner& learner() const noexcept { return learner_; }
  const ThinkOptions& options() const noexcept { return options_; }
  std::size_t queued() const noexcept { return queue_.size(); }
  /// Readable from any thread.
  ThinkCounters counters() const noexcept;

 private:
  void publish_counts() noexcept;
  /// After training: keep a copy of finite weights, or put the copy back.
  void keep_finite() noexcept;
  /// The weights as they are now are the ones to fall back on.
  void remember_weights() noexcept;
  void forget_fresh_scores() noexcept { fresh_count_ = fresh_next_ = 0; }

  ThinkOptions options_;
  Learner learner_;
  DivergenceMonitor monitor_;
  ExperienceQueue queue_;
  ExperienceRecord scratch_;
  std::vector<double> greedy_;
  std::vector<double> last_finite_;  ///< the weights after the last round that left them finite
  std::uint64_t nonfinite_restores_ = 0;
  std::atomic<std::uint64_t> saturated_{0};
  std::atomic<std::uint64_t> outside_{0}, widened_{0};
  std::atomic<double> divergence_value_{std::numeric_limits<double>::quiet_NaN()};
  std::atomic<double> divergence_limit_{std::numeric_limits<double>::quiet_NaN()};
  std::uint64_t budget_ = 0;
  std::uint64_t since_publish_ = 0;
  bool reset_pending_ = false;
  std::array<double, kFreshScores> fresh_squares_{};  // squared errors, a ring (score_fresh)
  std::size_t fresh_count_ = 0, fresh_next_ = 0;
  // Mirrors of the consumer's counts for other threads.
  std::atomic<std::uint64_t> stored_{0}, overwritten_{0}, replays_{0}, budget_seen_{0}, resets_{0},
      nonfinite_{0}, replay_bytes_{0}, updates_{0}, updates_skipped_{0};
  std::array<std::atomic<std::uint64_t>, status_count> refused_{};
};

}  // namespace wirefit
