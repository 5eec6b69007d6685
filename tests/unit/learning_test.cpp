// Learning on problems with a known optimum, from random weights, within a
// bounded number of thinks. These can fail.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "wirefit/common/learner.hpp"

namespace wirefit {
namespace {

double policy_error(Learner& l) {
  double total = 0.0;
  int n = 0;
  for (double x = -0.8; x <= 0.8001; x += 0.1) {
    std::vector<double> a(1);
    EXPECT_EQ(l.greedy(std::vector<double>{x}, a), Status::ok);
    total += std::fabs(a[0] - x);
    ++n;
  }
  return total / n;
}

// One-step (terminal) task: state x in [-1, 1] asks for action u = x, reward
// -4 (u - x)^2. With k = 1 (one-step Q-learning; advantage learning's
// expansion is meant for multi-step problems, §4.3.1) the greedy policy must
// come within 0.1 of u = x on average.
TEST(Learning, OneStepTaskReachesTheKnownOptimum) {
  LearnerParameters p;
  p.seed = 3;
  p.advantage_k = 1.0;
  p.exploration.kind = ExplorationKind::uniform;
  p.exploration.probability = 1.0;  // learn purely off-policy from random actions
  Learner l(1, 1, p);
  Rng env(17);
  const double initial = policy_error(l);
  for (int step = 0; step < 3000; ++step) {
    const std::vector<double> x = {env.uniform(-1.0, 1.0)};
    std::vector<double> u(1);
    ASSERT_EQ(l.act(x, u), Status::ok);
    const double e = u[0] - x[0];
    ASSERT_EQ(l.learn({x, u, {}, -4.0 * e * e, true}), Status::ok);
    l.think(50);
  }
  const double learned = policy_error(l);
  EXPECT_GT(initial, 0.25);
  EXPECT_LT(learned, 0.1) << "initial " << initial;
}

// Multi-step 1-D positioning with the thesis defaults (k 0.2, gamma 0.8):
// x_{t+1} = clamp(x_t + 0.2 u), reward -2 |x_{t+1}|, a new random start every
// 30 steps. The optimum drives x to 0 and holds it there. Most seeds must
// learn it within 2000 actions of 50 thinks each (the thesis too reports
// occasional failed runs, §4.4).
double positioning_error(Learner& l) {
  double total = 0.0;
  int n = 0;
  for (double start : {-0.9, -0.5, 0.5, 0.9}) {
    double x = start;
    std::vector<double> u(1);
    for (int t = 0; t < 30; ++t) {
      EXPECT_EQ(l.greedy(std::vector<double>{x}, u), Status::ok);
      x = std::clamp(x + 0.2 * u[0], -1.0, 1.0);
      if (t >= 10) {
        total += std::fabs(x);
        ++n;
      }
    }
  }
  return total / n;
}

TEST(Learning, PositioningWithThesisDefaultsReachesTheOptimum) {
  int learned = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    LearnerParameters p;
    p.seed = seed;
    Learner l(1, 1, p);
    Rng env(17);
    const double initial = positioning_error(l);
    double x = 0.0;
    for (int step = 0; step < 2000; ++step) {
      if (step % 30 == 0) x = env.uniform(-1.0, 1.0);
      const std::vector<double> s = {x};
      std::vector<double> u(1);
      ASSERT_EQ(l.act(s, u), Status::ok);
      const double next = std::clamp(x + 0.2 * u[0], -1.0, 1.0);
      ASSERT_EQ(l.learn({s, u, std::vector<double>{next}, -2.0 * std::fabs(next)}), Status::ok);
      l.think(50);
      x = next;
    }
    const double final_error = positioning_error(l);
    if (final_error < 0.05 && initial > 0.1) ++learned;
  }
  EXPECT_GE(learned, 4);
}

}  // namespace
}  // namespace wirefit
