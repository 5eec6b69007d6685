// 1-D tracking (Appendix A): dp/dt = 0.2 u, the Fig A.1 reward, target jumps
// flagged irrelevant, protocol bookkeeping, and a learning smoke test.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "wirefit/sim/controllers.hpp"
#include "wirefit/sim/track1d.hpp"

namespace wirefit::sim {
namespace {

TEST(Track1d, DynamicsAndRewardByHand) {
  EXPECT_DOUBLE_EQ(track_step(0.3, 1.0, 0.5), 0.4);   // 0.3 + 0.5 * 0.2 * 1
  EXPECT_DOUBLE_EQ(track_step(0.0, -0.5, 0.5), -0.05);
  EXPECT_DOUBLE_EQ(track_reward(0.5, -0.2), -0.9 * 0.5 - 0.1 * 0.2);
  TrackTask task(1000, 1000);
  task.reset(4);
  const double target = task.target();
  EXPECT_DOUBLE_EQ(task.state()[0], target);  // starts at p = 0
  EXPECT_DOUBLE_EQ(task.state()[1], 0.0);
  const std::vector<double> u{0.5};
  const StepResult r = task.step(u);
  EXPECT_DOUBLE_EQ(task.position(), 0.05);
  EXPECT_DOUBLE_EQ(task.state()[0], target - 0.05);
  EXPECT_DOUBLE_EQ(task.state()[1], 0.1);
  EXPECT_DOUBLE_EQ(r.reward, track_reward(target - 0.05, 0.1));
  EXPECT_FALSE(r.irrelevant);
}

TEST(Track1d, TargetJumpsAreIrrelevantAndSeeded) {
  TrackTask task(3, 3), same(3, 3), other(3, 3);
  task.reset(9);
  same.reset(9);
  other.reset(10);
  EXPECT_EQ(task.target(), same.target());
  EXPECT_NE(task.target(), other.target());
  const std::vector<double> u{0.0};
  EXPECT_FALSE(task.step(u).irrelevant);
  EXPECT_FALSE(task.step(u).irrelevant);
  const double before = task.target();
  const StepResult third = task.step(u);
  EXPECT_TRUE(third.irrelevant);
  EXPECT_EQ(task.last_target(), before);  // scored against the old target
  EXPECT_NE(task.target(), before);
  EXPECT_GE(task.target(), -1.0);
  EXPECT_LE(task.target(), 1.0);
}

TEST(TrackProtocol, BookkeepingAndBaselines) {
  TrackProtocol protocol;
  protocol.steps = 1000;
  protocol.block = 300;
  protocol.scored_blocks = 2;
  TrackBaseline baseline;
  const RunResult b = run_track_protocol(baseline, protocol, 1);
  ASSERT_EQ(b.series.size(), 4u);  // 300, 300, 300, 100 steps
  EXPECT_EQ(b.steps, 1000u);
  EXPECT_GT(b.irrelevant, 1000u / 60);
  EXPECT_LE(b.irrelevant, 1000u / 20);
  EXPECT_DOUBLE_EQ(b.score, (b.series[2] + b.series[3]) / 2);
  RandomController random(1);
  const RunResult r = run_track_protocol(random, protocol, 1);
  EXPECT_LT(b.score, 0.25 * r.score);
}

TEST(TrackProtocol, LearnerTracks) {
  TrackProtocol protocol;
  protocol.steps = 2000;
  LearnerParameters p;
  p.seed = 3;
  LearnerController learner(TrackTask::kStateSize, 1, p);
  const RunResult l = run_track_protocol(learner, protocol, 3);
  RandomController random(3);
  const RunResult r = run_track_protocol(random, protocol, 3);
  EXPECT_LT(l.score, 0.3 * r.score);
  EXPECT_EQ(learner.client().stats().rejected[static_cast<int>(Status::irrelevant)], l.irrelevant);
}

}  // namespace
}  // namespace wirefit::sim
