// The boat plant (§3.4): single Euler steps of Eq 3.7 checked by hand, the
// reward of Eq 3.8, the state layout, target moves flagged irrelevant, seeding.
#include "wirefit/sim/boat.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "wirefit/sim/boat_protocol.hpp"
#include "wirefit/sim/controllers.hpp"

namespace wirefit::sim {
namespace {

BoatState turning_boat() {
  BoatState s;
  s.heading = std::numbers::pi / 2;  // facing +y
  s.surge = 0.2;
  s.sway = 0.1;
  s.yaw_rate = 0.05;
  return s;
}

TEST(Boat, OneExplicitEulerStepOfEquation37ByHand) {
  const BoatState s = turning_boat();
  const BoatState n = boat_step(s, 1.0, -0.5, BoatIntegration::explicit_euler);
  // theta'' = 0.1 (1 + 0.5) - 0.15 * 0.05 = 0.1425; x'' = 0.1 * 0.5 - 0.15 * 0.2 = 0.02; y'' = -0.015.
  EXPECT_NEAR(n.yaw_rate, 0.05 + 0.1425, 1e-15);
  EXPECT_NEAR(n.surge, 0.2 + 0.02, 1e-15);
  EXPECT_NEAR(n.sway, 0.1 - 0.015, 1e-15);
  // Position moves by the old body velocities rotated by the old heading:
  // surge along +y, sway along -x.
  EXPECT_NEAR(n.x, -0.1, 1e-15);
  EXPECT_NEAR(n.y, 0.2, 1e-15);
  EXPECT_NEAR(n.heading, std::numbers::pi / 2 + 0.05, 1e-15);
  EXPECT_EQ(n.last_a, 1.0);
  EXPECT_EQ(n.last_b, -0.5);
}

TEST(Boat, OneSemiImplicitEulerStepOfEquation37ByHand) {
  const BoatState n = boat_step(turning_boat(), 1.0, -0.5, BoatIntegration::semi_implicit);
  // The velocities first (as above), then the heading with the new yaw rate
  // 0.1925, then the position with the new body velocities (0.22, 0.085)
  // rotated by the new heading pi/2 + 0.1925.
  EXPECT_NEAR(n.yaw_rate, 0.1925, 1e-15);
  EXPECT_NEAR(n.surge, 0.22, 1e-15);
  EXPECT_NEAR(n.sway, 0.085, 1e-15);
  const double a = 0.1925;
  EXPECT_NEAR(n.heading, std::numbers::pi / 2 + a, 1e-15);
  EXPECT_NEAR(n.x, -0.22 * std::sin(a) - 0.085 * std::cos(a), 1e-15);
  EXPECT_NEAR(n.y, 0.22 * std::cos(a) - 0.085 * std::sin(a), 1e-15);
}

TEST(Boat, OneWorldMomentumStepOfEquation37ByHand) {
  const BoatState n = boat_step(turning_boat(), 1.0, -0.5, BoatIntegration::world_momentum);
  // The new body velocities (0.22, 0.085) at the old heading pi/2 are the
  // world velocity (-0.085, 0.22); the position moves by it; the heading
  // turns by the new yaw rate; the same world velocity seen from the new
  // heading is the new surge and sway.
  const double a = 0.1925;
  EXPECT_NEAR(n.yaw_rate, a, 1e-15);
  EXPECT_NEAR(n.x, -0.085, 1e-15);
  EXPECT_NEAR(n.y, 0.22, 1e-15);
  EXPECT_NEAR(n.heading, std::numbers::pi / 2 + a, 1e-15);
  EXPECT_NEAR(n.surge, 0.22 * std::cos(a) + 0.085 * std::sin(a), 1e-15);
  EXPECT_NEAR(n.sway, 0.085 * std::cos(a) - 0.22 * std::sin(a), 1e-15);
}

TEST(Boat, OnlyWorldFrameMomentumTurnsSpeedIntoSway) {
  // Full ahead, then a hard turn: with body-frame velocities carried through
  // the rotation sway starts at 0 and stays 0; with world-frame momentum the
  // turning hull slides sideways.
  for (auto integration : {BoatIntegration::explicit_euler, BoatIntegration::semi_implicit,
                           BoatIntegration::world_momentum}) {
    BoatState s;
    for (int t = 0; t < 20; ++t) s = boat_step(s, 1.0, 1.0, integration);
    for (int t = 0; t < 10; ++t) s = boat_step(s, 1.0, -1.0, integration);
    if (integration == BoatIntegration::world_momentum) {
      EXPECT_LT(s.sway, -0.05) << boat_integration_name(integration);
    } else {
      EXPECT_EQ(s.sway, 0.0) << boat_integration_name(integration);
    }
  }
}

TEST(Boat, ASemiImplicitStepMovesTheBoatWithTheActionJustTaken) {
  // From rest, explicit Euler moves nothing in the first step; the other
  // readings move the boat by the velocity the thrust gave it.
  const BoatState rest;
  EXPECT_EQ(boat_step(rest, 1.0, 1.0, BoatIntegration::explicit_euler).x, 0.0);
  EXPECT_NEAR(boat_step(rest, 1.0, 1.0, BoatIntegration::semi_implicit).x, 0.2, 1e-15);
  EXPECT_NEAR(boat_step(rest, 1.0, 1.0, BoatIntegration::world_momentum).x, 0.2, 1e-15);
}

TEST(Boat, IntegrationNamesRoundTrip) {
  for (auto integration : {BoatIntegration::explicit_euler, BoatIntegration::semi_implicit,
                           BoatIntegration::world_momentum}) {
    BoatIntegration parsed = BoatIntegration::explicit_euler;
    EXPECT_TRUE(parse_boat_integration(boat_integration_name(integration), parsed));
    EXPECT_EQ(parsed, integration);
  }
  BoatIntegration unchanged = BoatIntegration::world_momentum;
  EXPECT_FALSE(parse_boat_integration("implicit", unchanged));
  EXPECT_EQ(unchanged, BoatIntegration::world_momentum);
}

TEST(Boat, RewardIsEquation38) {
  // -0.5 * 2 - 0.5 (0.25 + 1) - 2 ((0.5 - 0)^2 + (-1 - 0.5)^2) = -1 - 0.625 - 5 = -6.625.
  EXPECT_DOUBLE_EQ(boat_reward(2.0, 0.5, -1.0, 0.0, 0.5), -6.625);
  EXPECT_DOUBLE_EQ(boat_reward(0.0, 0.0, 0.0, 0.0, 0.0), 0.0);
}

TEST(Boat, StateLayoutAndTargetMoves) {
  BoatTask task(3);
  task.reset(4);
  ASSERT_EQ(task.state().size(), 7u);
  EXPECT_NEAR(std::hypot(task.state()[0], task.state()[1]), 1.0, 1e-12);  // one unit away
  const std::vector<double> action = {0.3, 0.3};
  EXPECT_FALSE(task.step(action).irrelevant);
  EXPECT_EQ(task.state()[5], 0.3);  // previous thrusts are in the state
  EXPECT_EQ(task.state()[6], 0.3);
  EXPECT_FALSE(task.step(action).irrelevant);
  const StepResult third = task.step(action);
  EXPECT_TRUE(third.irrelevant);  // the target moved inside this step
  EXPECT_EQ(task.last_target(), 0);
  EXPECT_NEAR(std::hypot(task.state()[0], task.state()[1]), 1.0, 1e-12);
  EXPECT_FALSE(task.step(action).irrelevant);
  EXPECT_EQ(task.last_target(), 1);
}

TEST(Boat, SameSeedSameTargets) {
  BoatTask a, b, c;
  a.reset(7);
  b.reset(7);
  c.reset(8);
  EXPECT_EQ(std::vector<double>(a.state().begin(), a.state().end()),
            std::vector<double>(b.state().begin(), b.state().end()));
  EXPECT_NE(a.state()[0], c.state()[0]);
}

// Protocol bookkeeping: 40 targets x 200 steps, 40 irrelevant transitions,
// the hand-coded baseline far better than random on the same protocol.
TEST(BoatProtocol, BaselineBeatsRandomAndBookkeepingAddsUp) {
  BoatProtocol protocol;
  BoatBaseline baseline;
  RandomController random(1);
  const RunResult b = run_boat_protocol(baseline, protocol, 1);
  const RunResult r = run_boat_protocol(random, protocol, 1);
  EXPECT_EQ(b.series.size(), 40u);
  EXPECT_EQ(b.irrelevant, 40u);
  EXPECT_EQ(b.steps, 8000u);
  EXPECT_EQ(b.terminal, 0u);
  double tail = 0.0;
  for (int t = 35; t < 40; ++t) tail += b.series[static_cast<std::size_t>(t)];
  EXPECT_DOUBLE_EQ(b.score, tail / 5);
  EXPECT_LT(b.score, 0.25);
  EXPECT_GT(r.score, 0.9);
}

// The protocol's reward metrics against hand-computed values. A boat that
// never fires stays where it is, so every target is exactly one unit away:
// score 1, reward -0.5 per step (Eq 3.8), no thrust.
class ConstantThrust final : public Controller {
 public:
  ConstantThrust(double a, double b) : a_(a), b_(b) {}
  void act(std::span<const double>, std::span<double> action) override {
    action[0] = a_;
    action[1] = b_;
  }

 private:
  double a_, b_;
};

double metric(const RunResult& r, const std::string& name) {
  for (const auto& [n, v] : r.metrics) {
    if (n == name) return v;
  }
  ADD_FAILURE() << "no metric " << name;
  return 0.0;
}

TEST(BoatProtocol, RewardMetricsOfStillAndSpinningBoats) {
  BoatProtocol protocol;
  ConstantThrust still(0.0, 0.0);
  const RunResult r = run_boat_protocol(still, protocol, 3);
  EXPECT_DOUBLE_EQ(r.score, 1.0);
  EXPECT_NEAR(metric(r, "scored_reward"), -0.5, 1e-12);
  EXPECT_DOUBLE_EQ(metric(r, "scored_thrust_energy"), 0.0);
  // Opposite full thrusts spin the boat on the spot (no surge, Eq 3.7): the
  // distance stays 1 and every scored step pays -0.5 - 0.5 (1 + 1) = -1.5;
  // the change penalty is paid only on the very first step, which is not scored.
  ConstantThrust spin(1.0, -1.0);
  const RunResult s = run_boat_protocol(spin, protocol, 3);
  EXPECT_NEAR(s.score, 1.0, 1e-12);
  EXPECT_NEAR(metric(s, "scored_reward"), -1.5, 1e-12);
  EXPECT_DOUBLE_EQ(metric(s, "scored_thrust_energy"), 2.0);
}

// Smoke test of learning on the boat with the thesis defaults, shortened to
// 20 targets: the learner must beat the random controller by a wide margin.
TEST(BoatProtocol, LearnerImprovesOnRandom) {
  BoatProtocol protocol;
  protocol.targets = 20;
  protocol.score_from = 16;
  protocol.score_to = 20;
  LearnerParameters p;
  p.seed = 1;
  LearnerController learner(BoatTask::kStateSize, 2, p);
  const RunResult l = run_boat_protocol(learner, protocol, 1);
  RandomController random(1);
  const RunResult r = run_boat_protocol(random, protocol, 1);
  EXPECT_LT(l.score, 0.8);
  EXPECT_LT(l.score, 0.5 * r.score);
  EXPECT_EQ(learner.client().stats().rejected[static_cast<int>(Status::irrelevant)], 20u);
}

// The hand-coded controller's gain scale and thrust limit, by hand on the
// first state of a run (target one unit off at bearing b, boat at rest):
// turn = g 1.5 b and forward = g 0.6 cos b, each bounded by the limit.
TEST(BoatBaseline, GainAndThrustLimitShapeItsCommands) {
  BoatTask task;
  task.reset(3);
  const double bearing = std::atan2(task.state()[1], task.state()[0]);
  ASSERT_GT(std::abs(bearing), 0.2);  // so that the limit below binds on the turn
  std::vector<double> action(2);
  BoatBaseline(0.2, 1.0).act(task.state(), action);
  EXPECT_DOUBLE_EQ(action[0], 0.2 * 0.6 * std::cos(bearing) + 0.2 * 1.5 * bearing);
  EXPECT_DOUBLE_EQ(action[1], 0.2 * 0.6 * std::cos(bearing) - 0.2 * 1.5 * bearing);
  BoatBaseline(1.0, 0.1).act(task.state(), action);
  const double forward = std::clamp(0.6 * std::cos(bearing), -0.1, 0.1);
  const double turn = std::copysign(0.1, bearing);
  EXPECT_DOUBLE_EQ(action[0], forward + turn);
  EXPECT_DOUBLE_EQ(action[1], forward - turn);
  EXPECT_THROW(BoatBaseline(0.0, 0.5), std::invalid_argument);
  EXPECT_THROW(BoatBaseline(1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(BoatBaseline(1.0, 1.5), std::invalid_argument);
  EXPECT_THROW(BoatBaseline(NAN, 0.5), std::invalid_argument);
  // On the protocol a gentler controller spends less thrust and holds station less tightly.
  BoatProtocol protocol;
  protocol.targets = 10;
  protocol.score_from = 1;
  protocol.score_to = 10;
  BoatBaseline sharp, gentle(1.0, 0.1);
  const RunResult a = run_boat_protocol(sharp, protocol, 2), b = run_boat_protocol(gentle, protocol, 2);
  EXPECT_LT(metric(b, "scored_thrust_energy"), metric(a, "scored_thrust_energy"));
  EXPECT_GT(b.score, a.score);
}

}  // namespace
}  // namespace wirefit::sim
