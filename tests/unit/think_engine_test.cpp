// The think engine (common/think_engine.hpp): what it learns depends only on
// the experiences it is given and its budget, never on how its work is cut
// into rounds or which thread does it; divergence is watched on the think
// side; a restored snapshot keeps the replays still owed.
#include "wirefit/common/think_engine.hpp"

#include <gtest/gtest.h>

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

#include "wirefit/common/threaded_learner.hpp"

namespace wirefit {
namespace {

struct Stream {
  std::vector<std::vector<double>> states, actions;
  std::vector<double> rewards;
};

Stream stream(int n, std::uint64_t seed) {
  Rng rng(seed);
  Stream s;
  for (int i = 0; i <= n; ++i) s.states.push_back({rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)});
  for (int i = 0; i < n; ++i) {
    s.actions.push_back({rng.uniform(-1, 1)});
    s.rewards.push_back(-rng.uniform());
  }
  return s;
}

ExperienceView at(const Stream& s, std::size_t i) {
  return {s.states[i], s.actions[i], s.states[i + 1], s.rewards[i]};
}

std::vector<double> weights(const Learner& l) {
  return {l.network().parameters().begin(), l.network().parameters().end()};
}

LearnerParameters small() {
  LearnerParameters p;
  p.hidden = 6;
  p.wires = 4;
  p.thinks = 30;
  p.seed = 11;
  return p;
}

// The same experiences and budget give the same weights bit for bit whether
// a round replays 1, 7 or 1,000 experiences. (When the experiences arrive
// is part of the computation: thinking after each one, as in lockstep, is
// not thinking after all of them.)
TEST(ThinkEngine, RoundsDoNotChangeWhatIsLearned) {
  const Stream s = stream(40, 3);
  std::vector<std::vector<double>> results[2];
  for (bool one_at_a_time : {true, false}) {
    for (int batch : {1, 7, 1000}) {
      ThinkOptions o;
      o.think_batch = batch;
      o.thinks_per_experience = 30;
      ThinkEngine engine(3, 1, small(), o, 64);
      for (std::size_t i = 0; i < 40; ++i) {
        engine.submit(at(s, i));
        if (one_at_a_time) engine.run_until_idle();
      }
      engine.run_until_idle();
      EXPECT_EQ(engine.counters().replays, 40u * 30);
      EXPECT_EQ(engine.counters().stored, 40u);
      results[one_at_a_time ? 0 : 1].push_back(weights(engine.learner()));
    }
  }
  for (const auto& by_arrival : results) {
    for (const auto& r : by_arrival) EXPECT_EQ(r, by_arrival.front());
  }
  EXPECT_NE(results[0].front(), results[1].front());
}

// The in-process threaded learner in lockstep computes exactly what an
// engine stepped by hand does, its think thread running or not in between.
TEST(ThinkEngine, ALockstepThreadedLearnerIsTheEngine) {
  const Stream s = stream(30, 5);
  ThinkOptions o;
  o.thinks_per_experience = 30;
  ThinkEngine engine(3, 1, small(), o, 64);
  ThreadedOptions t;
  t.thinks_per_experience = 30;
  t.priority = ThinkPriority::normal;
  ThreadedLearner threaded(3, 1, small(), t);
  threaded.start();
  for (std::size_t i = 0; i < 30; ++i) {
    engine.submit(at(s, i));
    engine.run_until_idle();
    ASSERT_EQ(threaded.learn(at(s, i)), Status::ok);
    if (i % 3 == 0) std::this_thread::yield();  // let the think thread take some rounds itself
    ASSERT_TRUE(threaded.wait_until_thought());
  }
  EXPECT_EQ(threaded.snapshot().weights, weights(engine.learner()));
  EXPECT_EQ(threaded.counters().replays, 30u * 30);
  threaded.stop();
}

// §7.6.2 on the think side: a run of high greedy values in the states of
// stored experiences resets the weights, keeps the experiences, and makes
// the fresh weights due for publication.
TEST(ThinkEngine, DivergenceIsWatchedOnTheStatesActedIn) {
  LearnerParameters p = small();
  p.divergence.threshold = -2.0;  // every value counts as too high
  p.divergence.window = 5;
  ThinkOptions o;
  o.thinks_per_experience = 0;
  ThinkEngine engine(3, 1, p, o, 64);
  const Stream s = stream(9, 7);
  const auto before = weights(engine.learner());
  for (std::size_t i = 0; i < 4; ++i) engine.submit(at(s, i));
  EXPECT_FALSE(engine.step().publish_due);
  EXPECT_EQ(weights(engine.learner()), before);
  engine.submit(at(s, 4));
  EXPECT_TRUE(engine.step().publish_due);
  EXPECT_NE(weights(engine.learner()), before);
  EXPECT_EQ(engine.counters().divergence_resets, 1u);
  EXPECT_EQ(engine.counters().stored, 5u);
}

// A raw reward of 1e308 (the reward transform off, targets unbounded)
// overflows the training. The engine puts back the weights the last finite
// round left, counts it, and publishes only finite weights; the snapshot
// decodes and the learning on ordinary experiences goes on.
TEST(ThinkEngine, NonFiniteWeightsAreUndoneCountedAndNeverPublished) {
  LearnerParameters p = small();
  p.reward_transform = false;
  p.wire_bound = 0.0;
  ThinkOptions o;
  o.thinks_per_experience = 10;
  o.think_batch = 5;
  ThinkEngine engine(3, 1, p, o, 64);
  const Stream s = stream(30, 17);
  for (std::size_t i = 0; i < 10; ++i) engine.submit(at(s, i));
  engine.run_until_idle();
  ASSERT_EQ(engine.counters().nonfinite_restores, 0u);
  ExperienceView huge = at(s, 10);
  huge.reward = 1e308;
  engine.submit(huge);
  bool due = false;
  do {
    due = engine.step().publish_due || due;
    for (double w : weights(engine.learner())) ASSERT_TRUE(std::isfinite(w));
  } while (!engine.idle());
  EXPECT_TRUE(due);
  EXPECT_GE(engine.counters().nonfinite_restores, 1u);
  EXPECT_EQ(engine.counters().stored, 11u);
  const Snapshot snap = engine.learner().snapshot();
  for (double w : snap.weights) ASSERT_TRUE(std::isfinite(w));  // so it encodes (SNAPSHOT.md refuses non-finite)
  // Without the guard the same experience leaves NaN weights: the test can fail.
  Learner bare(3, 1, p);
  for (std::size_t i = 0; i < 10; ++i) ASSERT_EQ(bare.learn(at(s, i)), Status::ok);
  ASSERT_EQ(bare.learn(huge), Status::ok);
  bare.think(200);
  const auto raw = weights(bare);
  EXPECT_FALSE(std::all_of(raw.begin(), raw.end(), [](double w) { return std::isfinite(w); }));
}

// A restored snapshot brings its own replay count; replays the budget still
// owed stay owed, and nothing already done is owed again.
TEST(ThinkEngine, RestoreKeepsTheReplaysStillOwed) {
  ThinkOptions o;
  o.thinks_per_experience = 10;
  o.think_batch = 4;
  ThinkEngine engine(3, 1, small(), o, 64);
  const Stream s = stream(3, 9);
  engine.submit(at(s, 0));
  engine.step();  // stores (budget 10) and replays 4: 6 owed
  ASSERT_EQ(engine.counters().replays, 4u);
  ThinkEngine other(3, 1, small(), o, 64);
  for (std::size_t i = 0; i < 3; ++i) ASSERT_EQ(other.preload(at(s, i)), Status::ok);
  other.learner().think(100);
  ASSERT_EQ(engine.restore(other.learner().snapshot()), SnapshotError::ok);
  EXPECT_EQ(engine.counters().replays, 100u);
  EXPECT_FALSE(engine.idle());
  EXPECT_TRUE(engine.run_until_idle());
  EXPECT_EQ(engine.counters().replays, 106u);
}

// The fresh quality figure (ThinkOptions::score_fresh; a think server's,
// PROTOCOL.md §4): every experience is scored by the weights as they were
// before any training on it. By hand, from a copy of the weights taken
// before each experience is given: the root mean square of target - Q(x, u)
// over the newest 256. Scoring moves no weight (bit for bit an engine that
// does not score), and the figure is forgotten when the weights are replaced.
TEST(ThinkEngine, TheFreshErrorScoresEachExperienceBeforeItIsTrainedOn) {
  LearnerParameters p = small();
  p.reward_transform = false;
  p.divergence.mode = DivergenceMode::off;
  ThinkOptions o;
  o.thinks_per_experience = 30;
  o.score_fresh = true;
  ThinkOptions plain = o;
  plain.score_fresh = false;
  ThinkEngine engine(3, 1, p, o, 64), reference(3, 1, p, plain, 64);
  EXPECT_TRUE(std::isnan(engine.fresh_error()));
  const Stream s = stream(300, 5);
  std::vector<double> squares;
  for (std::size_t i = 0; i < 300; ++i) {
    Network copy = engine.learner().network();
    NetworkWorkspace ws(copy.shape());
    const WireFitter& f = engine.learner().fitter();
    const auto top_q = [&](const std::vector<double>& x) {
      copy.forward(x.data(), ws);
      return ws.outputs[static_cast<std::size_t>(top_wire(f, ws.outputs.data())) * f.stride() + f.actions];
    };
    const double max_next = top_q(s.states[i + 1]);
    const double max_current = top_q(s.states[i]);
    const double target = advantage_target(s.rewards[i], false, max_next, max_current, p.gamma, p.advantage_k);
    copy.forward(s.states[i].data(), ws);
    const double q = wire_fit(f, ws.outputs.data(), s.actions[i].data()).q;
    squares.push_back((target - q) * (target - q));
    engine.submit(at(s, i));
    engine.run_until_idle();
    reference.submit(at(s, i));
    reference.run_until_idle();
  }
  double sum = 0.0;
  for (std::size_t i = squares.size() - ThinkEngine::kFreshScores; i < squares.size(); ++i) sum += squares[i];
  EXPECT_NEAR(engine.fresh_error(), std::sqrt(sum / static_cast<double>(ThinkEngine::kFreshScores)), 1e-12);
  EXPECT_EQ(weights(engine.learner()), weights(reference.learner()));
  EXPECT_TRUE(std::isnan(reference.fresh_error()));
  // Out of sample against in sample: the weights predict what they were trained on better.
  EXPECT_LT(engine.learner().recent_error(ThinkEngine::kFreshScores), engine.fresh_error());
  engine.reset_weights();
  EXPECT_TRUE(std::isnan(engine.fresh_error()));
  engine.submit(at(s, 0));
  engine.run_until_idle();
  EXPECT_TRUE(std::isfinite(engine.fresh_error()));
  ASSERT_EQ(engine.adopt(reference.learner().snapshot(), 0.125), SnapshotError::ok);
  EXPECT_TRUE(std::isnan(engine.fresh_error()));
  EXPECT_EQ(weights(engine.learner()), weights(reference.learner()));
  EXPECT_EQ(engine.learner().parameters().alpha, 0.125);
}

// The budget counts experiences stored, not offered: a refused one (here
// invalid) is counted by reason and earns no replays.
TEST(ThinkEngine, RefusedExperiencesAreCountedAndEarnNoBudget) {
  ThinkOptions o;
  o.thinks_per_experience = 10;
  ThinkEngine engine(3, 1, small(), o, 64);
  const Stream s = stream(2, 13);
  ExperienceView bad = at(s, 0);
  bad.invalid = true;
  engine.submit(bad);
  engine.submit(at(s, 1));
  engine.run_until_idle();
  EXPECT_EQ(engine.counters().stored, 1u);
  EXPECT_EQ(engine.counters().refused[static_cast<std::size_t>(Status::invalid_data)], 1u);
  EXPECT_EQ(engine.counters().budget, 10u);
  EXPECT_EQ(engine.counters().replays, 10u);
}

// A replay rate (ThinkOptions::max_replays_per_second) is a token bucket
// over the caller's clock: it fills at the rate, holds a tenth of a second's
// worth, and a round replays no more than it allows.
TEST(ThinkEngine, AReplayRateAllowsWhatItsClockHasEarned) {
  using namespace std::chrono_literals;
  const ReplayRate::Clock::time_point t0{};
  ReplayRate rate(1000.0, t0);
  EXPECT_TRUE(rate.capped());
  EXPECT_EQ(rate.allowance(t0), 0);
  EXPECT_EQ(rate.allowance(t0 + 20ms), 20);
  rate.spent(15);
  EXPECT_EQ(rate.allowance(t0 + 20ms), 5);
  EXPECT_EQ(rate.allowance(t0 + 10s), 100);  // at most 0.1 s's worth after a pause
  EXPECT_EQ(ReplayRate(0.0, t0).allowance(t0), std::numeric_limits<int>::max());

  ThinkOptions o;
  o.thinks_per_experience = 10;
  ThinkEngine engine(3, 1, small(), o, 64);
  const Stream s = stream(1, 17);
  engine.submit(at(s, 0));
  engine.step(3);
  EXPECT_EQ(engine.counters().replays, 3u);
  engine.step(0);
  EXPECT_EQ(engine.counters().replays, 3u);
  engine.step();
  EXPECT_EQ(engine.counters().replays, 10u);  // the budget's 10
}

// A round within a rate replays what the rate allows and spends what it
// replayed, so the next round at the same moment replays nothing.
TEST(ThinkEngine, ARoundWithinARateSpendsWhatItReplayed) {
  using namespace std::chrono_literals;
  ThinkOptions o;
  o.thinks_per_experience = 10;
  ThinkEngine engine(3, 1, small(), o, 64);
  engine.submit(at(stream(1, 17), 0));
  const ReplayRate::Clock::time_point t0{};
  ReplayRate rate(100.0, t0);
  engine.step(rate, t0 + 30ms);  // 3 earned
  EXPECT_EQ(engine.counters().replays, 3u);
  engine.step(rate, t0 + 30ms);
  EXPECT_EQ(engine.counters().replays, 3u);
  engine.step(rate, t0 + 80ms);  // 5 more earned
  EXPECT_EQ(engine.counters().replays, 8u);
}

// A think thread with a rate never replays faster than it, however idle the
// machine (a bound that load can only make easier to keep).
TEST(ThreadedLearner, AReplayRateBoundsTheThinkThread) {
  ThreadedOptions o;
  o.priority = ThinkPriority::normal;
  o.thinks_per_experience = ThinkOptions::unlimited;
  o.max_replays_per_second = 2000.0;
  const auto start = std::chrono::steady_clock::now();
  ThreadedLearner l(3, 1, small(), o);
  l.start();
  const Stream s = stream(5, 19);
  for (int i = 0; i < 5; ++i) ASSERT_EQ(l.learn(at(s, i)), Status::ok);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const std::uint64_t replays = l.counters().replays;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  l.stop();
  EXPECT_LE(static_cast<double>(replays), 2000.0 * elapsed + 1.0);
  EXPECT_EQ(l.counters().stored, 5u);
}

// The priority reaches the thread: SCHED_IDLE for idle, SCHED_OTHER for
// normal (one thread each: leaving SCHED_IDLE may need privileges).
TEST(ThinkEngine, PriorityIsAppliedToTheThread) {
  for (auto priority : {ThinkPriority::idle, ThinkPriority::normal}) {
    std::atomic<bool> done{false};
    std::thread t([&] {
      while (!done.load()) std::this_thread::yield();
    });
    EXPECT_TRUE(set_think_priority(t, priority));
    int policy = -1;
    sched_param param{};
    pthread_getschedparam(t.native_handle(), &policy, &param);
    EXPECT_EQ(policy, priority == ThinkPriority::idle ? SCHED_IDLE : SCHED_OTHER);
    done = true;
    t.join();
  }
}

TEST(ThinkEngine, PriorityNamesRoundTrip) {
  for (auto p : {ThinkPriority::idle, ThinkPriority::normal}) {
    ThinkPriority parsed = p == ThinkPriority::idle ? ThinkPriority::normal : ThinkPriority::idle;
    EXPECT_TRUE(parse_think_priority(think_priority_name(p), parsed));
    EXPECT_EQ(parsed, p);
  }
  ThinkPriority unchanged = ThinkPriority::idle;
  EXPECT_FALSE(parse_think_priority("realtime", unchanged));
  EXPECT_EQ(unchanged, ThinkPriority::idle);
}

}  // namespace
}  // namespace wirefit
