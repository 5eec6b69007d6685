// The pendulum swing-up (Gymnasium Pendulum-v1): one step by hand, the
// speed limit, angle wrapping, the mirror symmetry, and a hand-coded
// controller that beats random actions by far.
#include "wirefit/sim/pendulum.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "wirefit/sim/controllers.hpp"

namespace wirefit::sim {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(Pendulum, OneStepByHand) {
  // Horizontal and still, full torque: theta'' = 15 sin(pi/2) + 3 * 2 = 21 rad/s^2.
  double cost = 0.0;
  const PendulumState n = pendulum_step({kPi / 2, 0.0}, 2.0, cost);
  EXPECT_DOUBLE_EQ(n.theta_dot, 21.0 * 0.05);
  EXPECT_DOUBLE_EQ(n.theta, kPi / 2 + 21.0 * 0.05 * 0.05);  // the angle from the new rate
  EXPECT_DOUBLE_EQ(cost, kPi * kPi / 4 + 0.001 * 4.0);
  // The motor's limit: 5 N m acts as 2.
  double clipped = 0.0;
  EXPECT_EQ(pendulum_step({kPi / 2, 0.0}, 5.0, clipped).theta_dot, n.theta_dot);
  EXPECT_DOUBLE_EQ(clipped, cost);
  // The cost wraps the angle: 2 pi + 0.1 costs as 0.1, with the rate's term.
  pendulum_step({2 * kPi + 0.1, 3.0}, 0.0, cost);
  EXPECT_NEAR(cost, 0.01 + 0.1 * 9.0, 1e-12);
}

TEST(Pendulum, TheRateIsLimitedTo8) {
  double cost = 0.0;
  EXPECT_EQ(pendulum_step({kPi / 2, 7.9}, 2.0, cost).theta_dot, 8.0);
  EXPECT_EQ(pendulum_step({-kPi / 2, -7.9}, -2.0, cost).theta_dot, -8.0);
}

TEST(Pendulum, AnglesWrapToMinusPiPi) {
  EXPECT_NEAR(wrap_angle(0.0), 0.0, 1e-15);
  EXPECT_NEAR(wrap_angle(3 * kPi / 2), -kPi / 2, 1e-12);
  EXPECT_NEAR(wrap_angle(-3 * kPi / 2), kPi / 2, 1e-12);
  EXPECT_NEAR(wrap_angle(10 * kPi + 0.25), 0.25, 1e-12);
  EXPECT_GE(wrap_angle(kPi), -kPi);
  EXPECT_LT(wrap_angle(kPi), kPi);
}

// The plant is symmetric: from the mirrored state the mirrored torque gives
// the mirrored next state and the same reward, which pendulum_mirror encodes.
TEST(Pendulum, TheMirrorImageIsATransitionOfThePlant) {
  PendulumTask task;
  task.reset(3);
  task.set_physical({0.7, -1.3});
  std::vector<double> s(task.state().begin(), task.state().end());
  std::vector<double> a{0.4};
  const double reward = task.step(a).reward;
  std::vector<double> next(task.state().begin(), task.state().end());
  MutableExperience e{s, a, next, reward, false};
  pendulum_mirror(e);
  task.set_physical({-0.7, 1.3});
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(task.state()[static_cast<std::size_t>(i)], s[static_cast<std::size_t>(i)], 1e-12);
  EXPECT_DOUBLE_EQ(task.step(a).reward, reward);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(task.state()[static_cast<std::size_t>(i)], next[static_cast<std::size_t>(i)], 1e-12);
}

TEST(Pendulum, TheLearnerSeesCosSinAndTheRawRate) {
  PendulumTask task;
  task.reset(1);
  task.set_physical({0.3, -2.5});
  EXPECT_DOUBLE_EQ(task.state()[0], std::cos(0.3));
  EXPECT_DOUBLE_EQ(task.state()[1], std::sin(0.3));
  EXPECT_DOUBLE_EQ(task.state()[2], -2.5);
  EXPECT_FALSE(task.step(std::vector<double>{0.0}).terminal);  // episodes end by time only
}

// The hand-coded swing-up and balance scores near the best learned results
// (about -150); random torques about -1,200 (measured: docs/RESULTS.md).
TEST(Pendulum, TheHandCodedControllerSwingsUpAndBalances) {
  PendulumProtocol p;
  p.train_steps = 200;
  p.evaluation_episodes = 20;
  for (std::uint64_t seed : {1, 2, 3}) {
    PendulumBaseline baseline;
    RandomController random(seed);
    const double hand = run_pendulum_protocol(baseline, p, seed).score;
    const double chance = run_pendulum_protocol(random, p, seed).score;
    EXPECT_GT(hand, -250.0) << seed;
    EXPECT_LT(chance, -800.0) << seed;
  }
  // Upright and still, it stays there at almost no cost.
  PendulumTask task;
  task.reset(1);
  task.set_physical({0.0, 0.0});
  PendulumBaseline baseline;
  std::vector<double> action{0.0};
  double cost = 0.0;
  for (int i = 0; i < 200; ++i) {
    baseline.act(task.state(), action);
    cost -= task.step(action).reward;
  }
  EXPECT_LT(cost, 1e-9);
}

}  // namespace
}  // namespace wirefit::sim
