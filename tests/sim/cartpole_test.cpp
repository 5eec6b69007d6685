// Cart-pole (§4.5): Eq 4.3 checked by hand, limits, the scaled state, seeding,
// protocol bookkeeping and a learning smoke test.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "wirefit/sim/cartpole.hpp"
#include "wirefit/sim/controllers.hpp"

namespace wirefit::sim {
namespace {

// Pole at 0.1 rad, everything else at rest, no force. By hand:
// theta'' = g sin(0.1) / (l (4/3 - m_p cos^2(0.1) / (m_c + m_p)))
//         = 0.979366 / (0.5 (1.333333 - 0.090003)) = 1.575391;
// x'' = m_p l (-theta'' cos 0.1) / (m_c + m_p) = 0.05 (-1.567520) / 1.1 = -0.071251.
TEST(CartPole, Eq43AtRestByHand) {
  const CartPoleAccelerations a = cartpole_accelerations({0.0, 0.0, 0.1, 0.0}, 0.0);
  EXPECT_NEAR(a.theta_ddot, 1.5753912081738726, 1e-12);
  EXPECT_NEAR(a.x_ddot, -0.07125094609433567, 1e-12);
  const CartPoleState n = cartpole_step({0.0, 0.0, 0.1, 0.0}, 0.0);
  // Explicit Euler, 0.02 s: positions from the old rates, rates from the old accelerations.
  EXPECT_DOUBLE_EQ(n.x, 0.0);
  EXPECT_DOUBLE_EQ(n.theta, 0.1);
  EXPECT_NEAR(n.x_dot, -0.0014250189218867136, 1e-14);
  EXPECT_NEAR(n.theta_dot, 0.03150782416347745, 1e-14);
}

// Moving cart (friction terms active), full force; reference values from an
// independent evaluation of Eq 4.3 with the footnote's constants.
TEST(CartPole, Eq43MovingWithForce) {
  const CartPoleState n = cartpole_step({0.1, 0.5, -0.05, 0.3}, 10.0);
  EXPECT_NEAR(n.x, 0.11, 1e-15);
  EXPECT_NEAR(n.x_dot, 0.6957886482199891, 1e-12);
  EXPECT_NEAR(n.theta, -0.044, 1e-15);
  EXPECT_NEAR(n.theta_dot, -0.008025174604499585, 1e-12);
  // Pushing right tips the pole left (theta'' < 0) and accelerates the cart right.
  const CartPoleAccelerations a = cartpole_accelerations({0.0, 0.0, 0.0, 0.0}, 10.0);
  EXPECT_GT(a.x_ddot, 0.0);
  EXPECT_LT(a.theta_ddot, 0.0);
}

TEST(CartPole, FailsPastTwelveDegreesOrAtTheTrackEnds) {
  CartPoleTask task;  // 2.4 m track: ends at +-1.2 m
  task.reset(1);
  const std::vector<double> none{0.0};
  task.set_physical({0.0, 0.0, 0.2, 0.0});  // 11.5 degrees, falling
  StepResult r = task.step(none);
  EXPECT_FALSE(r.terminal);
  EXPECT_EQ(r.reward, 0.0);
  while (!r.terminal) r = task.step(none);
  EXPECT_EQ(r.reward, -1.0);
  EXPECT_GT(std::abs(task.physical().theta), CartPoleConstants::max_angle);
  task.set_physical({1.19, 1.0, 0.0, 0.0});
  r = task.step(none);
  EXPECT_TRUE(r.terminal);  // 1.19 + 0.02 > 1.2
  EXPECT_TRUE(task.failed());
  CartPoleTask long_track(4.8);
  long_track.reset(1);
  long_track.set_physical({1.19, 1.0, 0.0, 0.0});
  EXPECT_FALSE(long_track.step(none).terminal);
}

TEST(CartPole, ScaledStateAndForce) {
  CartPoleTask task;
  task.reset(3);
  task.set_physical({0.6, 0.75, CartPoleConstants::max_angle / 2, 1.0});
  const auto s = task.state();
  ASSERT_EQ(s.size(), 4u);
  EXPECT_DOUBLE_EQ(s[0], 0.5);
  EXPECT_DOUBLE_EQ(s[1], 0.5);
  EXPECT_DOUBLE_EQ(s[2], 0.5);
  EXPECT_DOUBLE_EQ(s[3], 0.5);
  // The action saturates at +-10 N.
  const CartPoleState before = task.physical();
  const std::vector<double> big{5.0};
  task.step(big);
  const CartPoleState expect = cartpole_step(before, 10.0);
  EXPECT_DOUBLE_EQ(task.physical().x_dot, expect.x_dot);
}

TEST(CartPole, SeedingDecidesTheStarts) {
  CartPoleTask a, b, c;
  a.reset(5);
  b.reset(5);
  c.reset(6);
  EXPECT_EQ(a.physical().theta, b.physical().theta);
  EXPECT_NE(a.physical().theta, c.physical().theta);
  EXPECT_LE(std::abs(a.physical().theta), CartPoleTask::start_spread);
}

TEST(CartPoleProtocol, BookkeepingAndBaselines) {
  CartPoleProtocol protocol;
  protocol.attempts = 30;
  protocol.max_steps = 2000;
  protocol.step_budget = 20000;
  CartPoleBaseline baseline;
  const RunResult b = run_cartpole_protocol(baseline, protocol, 1);
  // The hand-coded controller balances every attempt, so the budget ends the run.
  ASSERT_EQ(b.series.size(), 10u);
  for (double steps : b.series) EXPECT_EQ(steps, 2000.0);
  EXPECT_EQ(b.steps, 20000u);
  EXPECT_EQ(b.terminal, 0u);
  const auto metric = [](const RunResult& r, const std::string& name) {
    for (const auto& [n, v] : r.metrics) {
      if (n == name) return v;
    }
    ADD_FAILURE() << "no metric " << name;
    return -1.0;
  };
  EXPECT_EQ(metric(b, "first_balanced_attempt"), 1.0);
  EXPECT_EQ(metric(b, "balanced_attempts"), 10.0);
  EXPECT_EQ(metric(b, "balanced_after_first_fraction"), 1.0);
  RandomController random(1);
  const RunResult r = run_cartpole_protocol(random, protocol, 1);
  EXPECT_EQ(r.series.size(), 30u);  // random falls every time
  EXPECT_EQ(r.terminal, 30u);
  double total = 0.0;
  for (double steps : r.series) total += steps;
  EXPECT_EQ(static_cast<std::uint64_t>(total), r.steps);
  EXPECT_LT(r.score, 100.0);
  EXPECT_EQ(metric(r, "first_balanced_attempt"), 0.0);
}

// Learning smoke test: within 120 attempts the learner reaches a stretch of
// 10 attempts that keeps the pole up at least twice as long as random does.
// (The policy need not stay there: the thesis saw it degrade, §4.5.3.)
TEST(CartPoleProtocol, LearnerOutlastsRandom) {
  CartPoleProtocol protocol;
  protocol.attempts = 120;
  protocol.step_budget = 40000;
  LearnerParameters p;
  p.seed = 1;
  LearnerController learner(CartPoleTask::kStateSize, 1, p);
  const RunResult l = run_cartpole_protocol(learner, protocol, 1);
  RandomController random(1);
  const RunResult r = run_cartpole_protocol(random, protocol, 1);
  double best = 0.0;
  for (std::size_t i = 0; i + 10 <= l.series.size(); ++i) best = std::max(best, mean_of(l.series, i, i + 10));
  EXPECT_GT(best, 2.0 * r.score);
  EXPECT_EQ(learner.client().stats().learned, l.steps);  // every experience learned
}

}  // namespace
}  // namespace wirefit::sim
