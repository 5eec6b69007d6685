// act-learn-think-MT (Fig 5.5): act never waits for think, thinking happens,
// weights flow to the act side, refusals and drops are counted.
#include "wirefit/common/threaded_learner.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>
#include <limits>

namespace wirefit {
namespace {

TEST(ThreadedLearner, ThinksInTheBackgroundAndPublishesWeights) {
  LearnerParameters p;
  ThreadedOptions o;
  o.publish_every = 100;
  o.priority = ThinkPriority::normal;
  ThreadedLearner l(2, 1, p, o);
  l.start();
  const std::vector<double> s = {0.1, -0.1}, n = {0.2, 0.0};
  std::vector<double> a(1);
  for (int i = 0; i < 50; ++i) {
    ASSERT_EQ(l.act(s, a), Status::ok);
    ASSERT_EQ(l.learn({s, a, n, -0.1}), Status::ok);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  // Until every experience is stored and a weight set thought from them is in use
  // (the think thread may publish before it has drained the whole queue).
  while ((l.counters().stored < 50 || l.counters().swapped_in == 0) &&
         std::chrono::steady_clock::now() < deadline) {
    ASSERT_EQ(l.act(s, a), Status::ok);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  l.stop();
  const ThreadedCounters c = l.counters();
  EXPECT_EQ(c.learned, 50u);
  EXPECT_EQ(c.stored, 50u);
  EXPECT_GT(c.replays, 100u);
  EXPECT_GT(c.published, 0u);
  EXPECT_GT(c.swapped_in, 0u);
}

TEST(ThreadedLearner, RefusalsAreCountedOnTheActSide) {
  ThreadedLearner l(2, 1);
  const std::vector<double> s = {0.1, std::numeric_limits<double>::infinity()}, a = {0.0};
  EXPECT_EQ(l.learn({s, a, s, 0.0}), Status::not_finite);
  EXPECT_EQ(l.learn({a, a, a, 0.0}), Status::wrong_size);
  const auto c = l.counters();
  EXPECT_EQ(c.rejected[static_cast<int>(Status::not_finite)], 1u);
  EXPECT_EQ(c.rejected[static_cast<int>(Status::wrong_size)], 1u);
  EXPECT_EQ(c.learned, 0u);
}

// With a budget of thinks per experience, wait_until_thought returns once
// exactly that many replays are done and published.
TEST(ThreadedLearner, BudgetedThinkingMatchesThinksPerExperience) {
  ThreadedOptions o;
  o.thinks_per_experience = 30;
  o.priority = ThinkPriority::normal;
  ThreadedLearner l(2, 1, {}, o);
  l.start();
  const std::vector<double> s = {0.1, -0.1}, a = {0.3};
  for (int i = 0; i < 10; ++i) {
    ASSERT_EQ(l.learn({s, a, s, -0.1}), Status::ok);
    ASSERT_TRUE(l.wait_until_thought());
    EXPECT_EQ(l.counters().replays, 30u * (i + 1));
  }
  l.stop();
  EXPECT_EQ(l.counters().queue_dropped, 0u);
}

// The default budget is the learner's `thinks` per experience, also in real
// time: a think thread that nobody waits for stops there.
TEST(ThreadedLearner, TheDefaultRealTimeCapIsThinksPerExperience) {
  ThreadedOptions o;
  EXPECT_EQ(o.thinks_per_experience, ThinkOptions::parameters_thinks);
  o.priority = ThinkPriority::normal;
  LearnerParameters p;
  p.thinks = 13;
  ThreadedLearner l(2, 1, p, o);
  l.start();
  std::vector<double> s = {0.1, -0.1}, a = {0.3};
  for (int i = 0; i < 50; ++i) {
    s[0] = 0.01 * i;
    ASSERT_EQ(l.learn({s, a, s, -0.1}), Status::ok);  // never waiting
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (l.counters().replays < 13u * 50 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // nothing owed: no further thinking
  l.stop();
  EXPECT_EQ(l.counters().replays, 13u * 50);
  EXPECT_EQ(l.counters().stored, 50u);
}

// A budget of 0 thinks per experience means no thinking at all (not "no
// limit"), and wait_until_thought still returns.
TEST(ThreadedLearner, ZeroThinksPerExperienceNeverThinks) {
  ThreadedOptions o;
  o.thinks_per_experience = 0;
  o.publish_every = 0;  // taken as 1
  o.priority = ThinkPriority::normal;
  ThreadedLearner l(2, 1, {}, o);
  l.start();
  const std::vector<double> s = {0.1, -0.1}, a = {0.3};
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(l.learn({s, a, s, -0.1}), Status::ok);
    ASSERT_TRUE(l.wait_until_thought());
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  l.stop();
  EXPECT_EQ(l.counters().stored, 5u);
  EXPECT_EQ(l.counters().replays, 0u);
  EXPECT_EQ(l.counters().published, 0u);
}

// A full replay buffer overwrites its oldest experiences and says how many.
TEST(ThreadedLearner, FullReplayBufferCountsOverwrittenExperiences) {
  ThreadedOptions o;
  o.thinks_per_experience = 1;
  o.priority = ThinkPriority::normal;
  LearnerParameters p;
  p.replay_capacity = 4;
  ThreadedLearner l(2, 1, p, o);
  l.start();
  const std::vector<double> s = {0.1, -0.1}, a = {0.3};
  for (int i = 0; i < 10; ++i) {
    ASSERT_EQ(l.learn({s, a, s, -0.1}), Status::ok);
    ASSERT_TRUE(l.wait_until_thought());
  }
  l.stop();
  EXPECT_EQ(l.counters().stored, 10u);
  EXPECT_EQ(l.counters().replay_overwritten, 6u);
}

// A producer far faster than the think thread fills the queue: the oldest are
// dropped and every experience is accounted for.
TEST(ThreadedLearner, FullQueueDropsOldestAndCounts) {
  ThreadedOptions o;
  o.queue_capacity = 8;
  ThreadedLearner l(2, 1, {}, o);  // not started: nothing drains the queue
  const std::vector<double> s = {0.1, -0.1}, a = {0.3};
  for (int i = 0; i < 20; ++i) ASSERT_EQ(l.learn({s, a, s, -0.1}), Status::ok);
  EXPECT_EQ(l.counters().queue_dropped, 12u);
  EXPECT_EQ(l.counters().learned, 20u);
}

// Passive learning (§2.4.2): experiences another controller produced go
// straight into the buffer and are learned from before the learner acts.
TEST(ThreadedLearner, PreloadedExperiencesAreLearnedFrom) {
  ThreadedOptions o;
  o.priority = ThinkPriority::normal;
  ThreadedLearner l(2, 1, {}, o);
  const std::vector<double> s = {0.1, -0.1}, a = {0.3}, bad = {std::nan(""), 0.0};
  for (int i = 0; i < 20; ++i) ASSERT_EQ(l.preload({s, a, s, -0.1}), Status::ok);
  EXPECT_EQ(l.preload({bad, a, s, -0.1}), Status::not_finite);
  EXPECT_EQ(l.counters().stored, 20u);
  l.start();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (l.counters().replays < 100 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  l.stop();
  EXPECT_GE(l.counters().replays, 100u);
  EXPECT_EQ(l.snapshot().experiences, 20u);
}

}  // namespace
}  // namespace wirefit
