// The two-link reacher: its kinematics and first step by hand, friction that
// only dissipates, and a hand-coded reach that beats random torques by far;
// and the client's defaults (the modern learner) on it and on the pendulum.
#include "wirefit/sim/reacher.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "wirefit/client.hpp"
#include "wirefit/sim/controllers.hpp"
#include "wirefit/sim/pendulum.hpp"

namespace wirefit::sim {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(Reacher, TheTipByHand) {
  const auto straight = reacher_tip({0.0, 0.0, 0.0, 0.0});
  EXPECT_DOUBLE_EQ(straight[0], 2.0);
  EXPECT_DOUBLE_EQ(straight[1], 0.0);
  const auto bent = reacher_tip({kPi / 2, -kPi / 2, 0.0, 0.0});
  EXPECT_NEAR(bent[0], 1.0, 1e-12);
  EXPECT_NEAR(bent[1], 1.0, 1e-12);
}

// From rest at q2 = pi/2 (cos q2 = 0), M = [[3, 1], [1, 1]]: a torque of 1 N m
// on the elbow alone accelerates the joints by M^-1 (0, 1) = (-0.5, 1.5) rad/s^2.
TEST(Reacher, TheFirstStepByHand) {
  const ReacherState n = reacher_step({0.0, kPi / 2, 0.0, 0.0}, {0.0, 1.0});
  EXPECT_NEAR(n.w1, -0.5 * 0.05, 0.1 * 0.5 * 0.05);
  EXPECT_NEAR(n.w2, 1.5 * 0.05, 0.1 * 1.5 * 0.05);
  // Torques beyond the motors' 2 N m act as 2; the rates stop at 8 rad/s.
  const ReacherState a = reacher_step({0.0, kPi / 2, 0.0, 0.0}, {0.0, 5.0});
  const ReacherState b = reacher_step({0.0, kPi / 2, 0.0, 0.0}, {0.0, 2.0});
  EXPECT_EQ(a.w2, b.w2);
  ReacherState fast{0.0, 1.0, 7.99, -7.99};
  for (int i = 0; i < 5; ++i) fast = reacher_step(fast, {2.0, -2.0});
  EXPECT_LE(std::abs(fast.w1), 8.0);
  EXPECT_LE(std::abs(fast.w2), 8.0);
}

// Without torque the kinetic energy 1/2 q'^T M(q) q' only falls (friction).
TEST(Reacher, FrictionOnlyDissipates) {
  auto energy = [](const ReacherState& s) {
    const double c2 = std::cos(s.q2);
    const double m11 = 3.0 + 2.0 * c2, m12 = 1.0 + c2, m22 = 1.0;
    return 0.5 * (m11 * s.w1 * s.w1 + 2.0 * m12 * s.w1 * s.w2 + m22 * s.w2 * s.w2);
  };
  ReacherState s{0.3, 1.1, 2.0, -3.0};
  double before = energy(s);
  for (int i = 0; i < 200; ++i) {
    s = reacher_step(s, {0.0, 0.0});
    const double now = energy(s);
    EXPECT_LE(now, before * (1.0 + 1e-3)) << i;
    before = now;
  }
  EXPECT_LT(before, 0.1 * energy({0.3, 1.1, 2.0, -3.0}));
}

TEST(Reacher, TheLearnerSeesAnglesRatesAndTheTargetLessTheTip) {
  ReacherTask task;
  task.reset(1);
  task.set_physical({0.5, -0.2, 1.5, -2.0}, {0.4, 1.2});
  const auto tip = reacher_tip(task.physical());
  const std::vector<double> want{std::cos(0.5), std::sin(0.5), std::cos(-0.2), std::sin(-0.2), 1.5, -2.0,
                                 0.4 - tip[0], 1.2 - tip[1]};
  for (std::size_t i = 0; i < want.size(); ++i) EXPECT_DOUBLE_EQ(task.state()[i], want[i]) << i;
  const double distance = task.distance();
  const StepResult r = task.step(std::vector<double>{0.0, 0.0});
  EXPECT_FALSE(r.terminal);  // episodes end by time only
  EXPECT_NEAR(r.reward, -task.distance(), 1e-12);  // no effort, no effort cost
  EXPECT_NE(task.distance(), distance);
}

// The hand-coded reach closes in on each target; random torques do not.
TEST(Reacher, TheHandCodedControllerReachesAndRandomDoesNot) {
  ReacherProtocol p;
  p.train_steps = 200;
  p.evaluation_episodes = 20;
  for (std::uint64_t seed : {1, 2, 3}) {
    ReacherBaseline baseline;
    RandomController random(seed);
    const double hand = run_reacher_protocol(baseline, p, seed).score;
    const double chance = run_reacher_protocol(random, p, seed).score;
    EXPECT_GT(hand, -75.0) << seed;
    EXPECT_LT(chance, -120.0) << seed;
  }
}

// The client's defaults, the modern learner, on the pendulum: 10,000 steps
// take it from random (about -1,200) to a swing-up (docs/RESULTS.md: a
// median of -162 over seeds 101-120).
TEST(ModernLearnerLearns, ThePendulumSwingUpIn10000Steps) {
  PendulumProtocol p;
  p.train_steps = 10000;
  LearnerController learner(PendulumTask::kStateSize, 1, client_parameters());
  EXPECT_GT(run_pendulum_protocol(learner, p, 101).score, -300.0);
}

}  // namespace
}  // namespace wirefit::sim
