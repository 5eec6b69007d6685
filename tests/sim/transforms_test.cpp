// Off-policy transformations (§2.4.1, §3.4.2) checked against the plants
// themselves: a phantom-target experience is exactly what the boat would have
// experienced with its target there, and a mirrored experience is what the
// mirrored plant does. Also passive-then-active control.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "wirefit/sim/boat.hpp"
#include "wirefit/sim/cartpole.hpp"
#include "wirefit/sim/controllers.hpp"
#include "wirefit/sim/suite.hpp"
#include "wirefit/sim/track1d.hpp"

namespace wirefit::sim {
namespace {

/// Observation of a boat state (the BoatTask's layout), computed independently.
std::vector<double> observe(const BoatState& b) {
  const double dx = b.target_x - b.x, dy = b.target_y - b.y;
  const double c = std::cos(b.heading), s = std::sin(b.heading);
  return {dx * c + dy * s, -dx * s + dy * c, b.surge, b.sway, b.yaw_rate, b.last_a, b.last_b};
}

struct Recorded {
  std::vector<double> state, action, next;
  double reward;
  MutableExperience view() { return {state, action, next, reward, false}; }
};

Recorded record(const BoatState& b, double a, double bb,
                BoatIntegration integration = BoatIntegration::semi_implicit) {
  const BoatState n = boat_step(b, a, bb, integration);
  Recorded r{observe(b), {a, bb}, observe(n), 0.0};
  r.reward = boat_reward(std::hypot(r.next[0], r.next[1]), a, bb, b.last_a, b.last_b);
  return r;
}

BoatState moving_boat() {
  BoatState b;
  b.x = 0.3;
  b.y = -0.2;
  b.heading = 0.7;
  b.surge = 0.4;
  b.sway = 0.05;
  b.yaw_rate = 0.25;
  b.last_a = 0.6;
  b.last_b = -0.3;
  b.target_x = 1.0;
  b.target_y = 0.5;
  return b;
}

TEST(PhantomTargets, MovedTargetMatchesTheSimulator) {
  for (auto integration : {BoatIntegration::explicit_euler, BoatIntegration::semi_implicit,
                           BoatIntegration::world_momentum}) {
    const BoatState b = moving_boat();
    Recorded real = record(b, 0.8, 0.1, integration);
    // The same boat and action with the target moved by (0.4, -0.7) in the world frame.
    BoatState phantom = b;
    const double wx = 0.4, wy = -0.7;
    phantom.target_x += wx;
    phantom.target_y += wy;
    Recorded expected = record(phantom, 0.8, 0.1, integration);
    // The same offset in the body frame of the first state.
    const double c = std::cos(b.heading), s = std::sin(b.heading);
    MutableExperience e = real.view();
    boat_move_target(e, wx * c + wy * s, -wx * s + wy * c, integration);
    for (int i = 0; i < 7; ++i) {
      EXPECT_NEAR(e.state[i], expected.state[i], 1e-12) << boat_integration_name(integration) << " " << i;
      EXPECT_NEAR(e.next_state[i], expected.next[i], 1e-12) << boat_integration_name(integration) << " " << i;
    }
    EXPECT_NEAR(e.reward, expected.reward, 1e-12);
    EXPECT_NE(e.reward, real.reward);
  }
}

TEST(PhantomTargets, ProbabilityZeroKeepsAndOneAlwaysMoves) {
  const BoatState b = moving_boat();
  Rng rng(3);
  const BoatPhantomTargets never(0.0), always(1.0, 0.5);
  int moved = 0;
  for (int i = 0; i < 200; ++i) {
    Recorded r = record(b, 0.2, 0.2);
    MutableExperience e = r.view();
    never.apply(e, rng);
    EXPECT_EQ(e.state[0], observe(b)[0]);
    always.apply(e, rng);
    const double offset = std::hypot(e.state[0] - observe(b)[0], e.state[1] - observe(b)[1]);
    EXPECT_LE(offset, 0.5 + 1e-12);
    if (offset > 0.0) ++moved;
    EXPECT_EQ(e.action[0], 0.2);  // the action is what was done
  }
  EXPECT_EQ(moved, 200);
}

TEST(Mirror, BoatMirrorMatchesTheMirroredPlant) {
  const BoatState b = moving_boat();
  Recorded real = record(b, 0.8, 0.1);
  // Reflect the world in the boat's heading axis: heading -> -heading with y -> -y
  // (reflect in the x axis after rotating the heading to 0 keeps it simple:
  // reflect about the world x axis and negate every sideways quantity).
  BoatState m = b;
  m.y = -b.y;
  m.heading = -b.heading;
  m.sway = -b.sway;
  m.yaw_rate = -b.yaw_rate;
  m.target_y = -b.target_y;
  m.last_a = b.last_b;
  m.last_b = b.last_a;
  Recorded expected = record(m, 0.1, 0.8);  // thrusters swap sides
  MutableExperience e = real.view();
  boat_mirror(e);
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(e.state[i], expected.state[i], 1e-12) << i;
    EXPECT_NEAR(e.next_state[i], expected.next[i], 1e-12) << i;
  }
  EXPECT_EQ(e.action[0], 0.1);
  EXPECT_EQ(e.action[1], 0.8);
  EXPECT_NEAR(e.reward, expected.reward, 1e-12);
}

// Behind a DelayedPlant the boat's state carries pending (A, B) commands after
// the previous thrusts; mirroring swaps every pair.
TEST(Mirror, BoatMirrorSwapsPendingCommandsToo) {
  std::vector<double> s{1, 2, 3, 4, 5, 0.1, 0.2, 0.3, 0.4}, n = s, u{0.6, 0.7};
  MutableExperience e{s, u, n, -0.5, false};
  boat_mirror(e);
  EXPECT_EQ(s, (std::vector<double>{1, -2, 3, -4, -5, 0.2, 0.1, 0.4, 0.3}));
  EXPECT_EQ(n, s);
  EXPECT_EQ(u, (std::vector<double>{0.7, 0.6}));
}

TEST(Mirror, CartPoleMirrorMatchesTheMirroredPlant) {
  const CartPoleState s{0.2, -0.3, 0.05, 0.4};
  const CartPoleState n = cartpole_step(s, 3.0);
  const CartPoleState mirrored = cartpole_step({-s.x, -s.x_dot, -s.theta, -s.theta_dot}, -3.0);
  EXPECT_NEAR(mirrored.x, -n.x, 1e-15);
  EXPECT_NEAR(mirrored.x_dot, -n.x_dot, 1e-15);
  EXPECT_NEAR(mirrored.theta, -n.theta, 1e-15);
  EXPECT_NEAR(mirrored.theta_dot, -n.theta_dot, 1e-15);
  std::vector<double> a{0.1, 0.2, 0.3, 0.4}, u{0.3}, b{0.5, 0.6, 0.7, 0.8};
  MutableExperience e{a, u, b, -1.0, true};
  cartpole_mirror(e);
  EXPECT_EQ(a, (std::vector<double>{-0.1, -0.2, -0.3, -0.4}));
  EXPECT_EQ(u[0], -0.3);
  EXPECT_EQ(b[3], -0.8);
  EXPECT_EQ(e.reward, -1.0);
  EXPECT_TRUE(e.terminal);
}

TEST(Mirror, TrackMirrorNegatesErrorVelocityAndAction) {
  std::vector<double> a{0.5, 0.1}, u{0.5}, b{0.45, 0.1};
  MutableExperience e{a, u, b, track_reward(0.45, 0.1), false};
  track_mirror(e);
  EXPECT_EQ(a, (std::vector<double>{-0.5, -0.1}));
  EXPECT_EQ(b, (std::vector<double>{-0.45, -0.1}));
  EXPECT_EQ(u[0], -0.5);
  EXPECT_EQ(e.reward, track_reward(-0.45, -0.1));
}

TEST(Transforms, RandomlyAppliedAndChain) {
  Rng rng(1);
  const RandomlyApplied never(&track_mirror, 0.0), always(&track_mirror, 1.0);
  std::vector<double> a{0.5, 0.1}, u{0.5}, b{0.45, 0.1};
  MutableExperience e{a, u, b, 0.0, false};
  never.apply(e, rng);
  EXPECT_EQ(a[0], 0.5);
  always.apply(e, rng);
  EXPECT_EQ(a[0], -0.5);
  TransformChain chain;
  chain.add(std::make_unique<RandomlyApplied>(&track_mirror, 1.0));
  chain.add(std::make_unique<RandomlyApplied>(&track_mirror, 1.0));
  chain.apply(e, rng);  // twice mirrored is the identity
  EXPECT_EQ(a[0], -0.5);
  EXPECT_FALSE(chain.empty());
}

/// Records who acted.
class Tagged final : public Controller {
 public:
  explicit Tagged(double tag) : tag_(tag) {}
  void act(std::span<const double>, std::span<double> action) override { action[0] = tag_; }
  void observe(std::span<const double>, std::span<const double> action, std::span<const double>,
               const StepResult&, bool) override {
    seen.push_back(action[0]);
  }
  std::vector<double> seen;

 private:
  double tag_;
};

TEST(PassiveThenActive, TeacherDrivesThenLearnerAndLearnerSeesEverything) {
  Tagged teacher(0.25), learner(-0.5);
  PassiveThenActive c(teacher, learner, 3);
  TrackTask task;
  task.reset(1);
  ControlLoop loop(task, c, false);
  for (int i = 0; i < 5; ++i) loop.step();
  EXPECT_EQ(learner.seen, (std::vector<double>{0.25, 0.25, 0.25, -0.5, -0.5}));
  EXPECT_FALSE(c.passive());
}

TEST(Suite, TasksAndOptionChecks) {
  for (auto name : {"boat", "cartpole", "track1d"}) {
    const TaskSpec* t = find_task(name);
    ASSERT_NE(t, nullptr) << name;
    SimOptions o;
    EXPECT_EQ(t->check(o), "") << name;
    o.mirror = 1.5;
    EXPECT_NE(t->check(o), "") << name;
  }
  EXPECT_EQ(find_task("nosuchtask"), nullptr);
  SimOptions phantom;
  phantom.phantom = 1.0;
  EXPECT_EQ(find_task("boat")->check(phantom), "");
  EXPECT_NE(find_task("cartpole")->check(phantom), "");
  EXPECT_NE(find_task("track1d")->check(phantom), "");
  EXPECT_EQ(find_task("boat")->transforms(SimOptions{}), nullptr);
  EXPECT_NE(find_task("boat")->transforms(phantom), nullptr);
}

// Passive-then-active on the boat: 10 targets driven by the hand-coded
// controller (with exploration), then 15 driven by the learner, which ends
// far better than random. The metric reports the first 5 active targets.
TEST(Suite, PassiveThenActiveBoatLearnsFromTheBaseline) {
  SimOptions o;
  o.boat.targets = 25;
  o.boat.score_from = 21;
  o.boat.score_to = 25;
  o.passive_steps = 10 * 200;
  const TaskSpec* boat = find_task("boat");
  LearnerParameters p;
  p.seed = 4;
  LearnerController learner(BoatTask::kStateSize, 2, p);
  auto teacher = boat->baseline(o);
  PassiveThenActive c(*teacher, learner, o.passive_steps, p.exploration.probability, 4);
  const RunResult r = boat->run(c, o, 4);
  double after = -1.0, first_active = 0.0;
  for (const auto& [name, value] : r.metrics) {
    if (name == "score_after_passive") after = value;
    if (name == "first_active_unit") first_active = value;
  }
  EXPECT_EQ(first_active, 11.0);
  EXPECT_DOUBLE_EQ(after, mean_of(r.series, 10, 15));
  EXPECT_LT(r.score, 0.8);
  EXPECT_LT(mean_of(r.series, 0, 10), 0.5);  // the teacher drove well, exploration and all
  EXPECT_EQ(learner.client().stats().learned, 25u * 200 - 25);
}

// A passive phase as long as the run leaves nothing to score after it.
TEST(Suite, NoScoreAfterAPassivePhaseThatCoversTheRun) {
  SimOptions o;
  o.boat.targets = 3;
  o.boat.score_from = 1;
  o.boat.score_to = 3;
  o.passive_steps = 3 * 200;
  const TaskSpec* boat = find_task("boat");
  auto teacher = boat->baseline(o);
  RandomController learner(1);
  PassiveThenActive c(*teacher, learner, o.passive_steps, 0.0, 1);
  const RunResult r = boat->run(c, o, 1);
  for (const auto& [name, value] : r.metrics) EXPECT_NE(name, "score_after_passive") << value;
  EXPECT_LT(r.score, 0.25);  // the teacher drove every target
}

}  // namespace
}  // namespace wirefit::sim
