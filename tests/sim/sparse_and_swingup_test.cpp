// The mountain car and the cart-pole swing-up (beyond the thesis): their
// dynamics by hand, terminal goals that end an episode, hand-coded controllers
// that solve them where random actions do not, and the client's defaults on
// the swing-up.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "wirefit/client.hpp"
#include "wirefit/sim/controllers.hpp"
#include "wirefit/sim/mountain_car.hpp"
#include "wirefit/sim/swingup.hpp"

namespace wirefit::sim {
namespace {

TEST(MountainCar, OneStepByHand) {
  bool goal = true;
  // v' = 0 + 0.0015 * 1 - 0.0025 cos(3 * -0.5); x' = -0.5 + v'.
  const MountainCarState n = mountain_car_step({-0.5, 0.0}, 1.0, &goal);
  const double v = 0.0015 - 0.0025 * std::cos(-1.5);
  EXPECT_DOUBLE_EQ(n.v, v);
  EXPECT_DOUBLE_EQ(n.x, -0.5 + v);
  EXPECT_FALSE(goal);
  // Forces beyond +-1 act as +-1; the speed stops at 0.07; the left wall stops the car.
  EXPECT_EQ(mountain_car_step({-0.5, 0.0}, 5.0, nullptr), n);
  EXPECT_DOUBLE_EQ(mountain_car_step({0.5, 0.0699}, 1.0, nullptr).v, 0.07);
  const MountainCarState wall = mountain_car_step({-1.19, -0.05}, -1.0, nullptr);
  EXPECT_DOUBLE_EQ(wall.x, -1.2);
  EXPECT_DOUBLE_EQ(wall.v, 0.0);
  // The flag: x' >= 0.45 moving right.
  mountain_car_step({0.44, 0.02}, 1.0, &goal);
  EXPECT_TRUE(goal);
}

TEST(MountainCar, TheFlagIsTerminalAndPaysOneHundredLessTheEffort) {
  MountainCarTask task;
  task.reset(1);
  EXPECT_GE(task.state()[0], -0.6);
  EXPECT_LE(task.state()[0], -0.4);
  EXPECT_EQ(task.state()[1], 0.0);
  task.set_physical({0.44, 0.02});
  const StepResult r = task.step(std::vector<double>{0.5});
  EXPECT_TRUE(r.terminal);
  EXPECT_DOUBLE_EQ(r.reward, 100.0 - 0.1 * 0.25);
  task.set_physical({-0.5, 0.0});
  const StepResult s = task.step(std::vector<double>{-0.5});
  EXPECT_FALSE(s.terminal);
  EXPECT_DOUBLE_EQ(s.reward, -0.025);
}

// Rocking reaches the flag in every episode and ends it there; random pushes
// and doing nothing never do.
TEST(MountainCar, RockingReachesTheFlagAndRandomDoesNot) {
  MountainCarProtocol p;
  p.train_steps = 999 * 3;
  p.evaluation_episodes = 5;
  MountainCarBaseline baseline;
  RandomController random(3);
  const RunResult hand = run_mountain_car_protocol(baseline, p, 1);
  const RunResult chance = run_mountain_car_protocol(random, p, 1);
  auto metric = [](const RunResult& r, const std::string& name) {
    for (const auto& [key, value] : r.metrics) {
      if (key == name) return value;
    }
    ADD_FAILURE() << name;
    return -1.0;
  };
  EXPECT_EQ(metric(hand, "evaluation_terminal_episodes"), 5.0);
  EXPECT_EQ(metric(hand, "first_terminal_episode"), 1.0);
  EXPECT_GT(hand.score, 85.0);
  EXPECT_EQ(metric(chance, "training_terminal_episodes"), 0.0);
  EXPECT_LT(chance.score, -25.0);
  // An episode that ends at the flag is shorter than 999 steps: training used fewer steps in all.
  EXPECT_LT(hand.steps, 999 * 8);
  EXPECT_EQ(chance.steps, 999 * 8);
}

TEST(SwingUp, TheWallsStopTheCartAndTheRewardIsUprightness) {
  const CartPoleState at_wall = swingup_step({2.39, 3.0, 0.0, 0.0}, 10.0);
  EXPECT_DOUBLE_EQ(at_wall.x, 2.4);
  EXPECT_DOUBLE_EQ(at_wall.x_dot, 0.0);
  SwingUpTask task;
  task.reset(2);
  EXPECT_NEAR(std::abs(task.physical().theta - std::numbers::pi), 0.0, 0.1 + 1e-12);
  EXPECT_NEAR(task.state()[2], -1.0, 0.01);  // cos theta: hanging down
  task.set_physical({1.2, 0.0, 0.0, 0.0});
  const StepResult r = task.step(std::vector<double>{0.0});
  // Nearly upright after 0.02 s, half way to the wall, no effort.
  EXPECT_NEAR(r.reward, std::cos(task.physical().theta) - 0.1 * 0.25, 1e-6);
  EXPECT_FALSE(r.terminal);
}

// Energy is conserved without force or friction to within the integrator's error.
TEST(SwingUp, AFreePendulumKeepsItsEnergy) {
  CartPoleState s{0.0, 0.0, 2.0, 0.0};
  // Pole energy about the pivot with the cart held still is not conserved when the cart moves, so
  // check the whole system's: cart + pole kinetic and the pole's potential.
  auto energy = [](const CartPoleState& c) {
    const double m = CartPoleConstants::pole_mass, M = CartPoleConstants::cart_mass, l = CartPoleConstants::half_length;
    const double vx = c.x_dot + l * std::cos(c.theta) * c.theta_dot, vy = -l * std::sin(c.theta) * c.theta_dot;
    return 0.5 * M * c.x_dot * c.x_dot + 0.5 * m * (vx * vx + vy * vy) +
           0.5 * (m * l * l / 3.0) * c.theta_dot * c.theta_dot + m * CartPoleConstants::g * l * std::cos(c.theta);
  };
  const double start = energy(s);
  for (int i = 0; i < 500; ++i) s = swingup_step(s, 0.0);
  EXPECT_NEAR(energy(s), start, 0.02 * std::abs(start) + 0.01);
}

// The hand-coded swing-up holds the pole up in every episode; random forces never do.
TEST(SwingUp, TheHandCodedControllerSwingsUpAndBalancesAndRandomDoesNot) {
  SwingUpProtocol p;
  p.train_steps = 500;
  p.evaluation_episodes = 10;
  SwingUpBaseline baseline;
  RandomController random(5);
  const RunResult hand = run_swingup_protocol(baseline, p, 3);
  const RunResult chance = run_swingup_protocol(random, p, 3);
  auto balanced = [](const RunResult& r) {
    for (const auto& [key, value] : r.metrics) {
      if (key == "balanced_episodes") return value;
    }
    return -1.0;
  };
  EXPECT_EQ(balanced(hand), 10.0);
  EXPECT_GT(hand.score, 300.0);
  EXPECT_EQ(balanced(chance), 0.0);
  EXPECT_LT(chance.score, -300.0);
}

}  // namespace
}  // namespace wirefit::sim
