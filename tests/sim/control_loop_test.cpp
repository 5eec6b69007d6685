// Several behaviours sharing one plant (§6.1, §6.6): routing of acting and
// observing, validity per behaviour, vetoes, bad configurations, and
// learning a behaviour purely from steps another behaviour drove.
#include "wirefit/sim/control_loop.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "wirefit/common/random.hpp"
#include "wirefit/sim/controllers.hpp"
#include "wirefit/sim/delayed_plant.hpp"
#include "wirefit/sim/track1d.hpp"

namespace wirefit::sim {
namespace {

// One object moved by a velocity command (dp/dt = 0.2 u, Appendix A) and two
// behaviours: behaviour 0 tracks target A, behaviour 1 target B. Each sees
// [its target - p, velocity] and earns the Fig A.1 reward for its own error.
// A jumps every 40 steps, B every 50 (irrelevant for that behaviour only).
// B is out of view (invalid) while |B - p| > 1.2. Vetoes |u| > 0.9 when
// `vetoing`, holding still instead.
class TwoTargets final : public Plant {
 public:
  bool vetoing = false;
  std::string_view name() const noexcept override { return "two-targets"; }
  int behaviour_count() const noexcept override { return 2; }
  std::string_view behaviour_name(int b) const noexcept override { return b == 0 ? "track-a" : "track-b"; }
  int state_size(int) const noexcept override { return 2; }
  int action_size() const noexcept override { return 1; }
  double control_period() const noexcept override { return TrackTask::kPeriod; }
  void reset(std::uint64_t seed) override {
    rng_.reseed(seed);
    p_ = v_ = 0.0;
    steps_ = 0;
    targets_ = {rng_.uniform(-1.0, 1.0), rng_.uniform(-1.0, 1.0)};
    observe();
  }
  std::span<const double> state(int b) const noexcept override { return states_[static_cast<std::size_t>(b)]; }
  bool state_valid(int b) const noexcept override { return b == 0 || std::abs(targets_[1] - p_) <= 1.2; }
  void step(std::span<const double> action, std::span<StepResult> results) override {
    const double u = std::clamp(action[0], -1.0, 1.0);
    p_ = track_step(p_, u, TrackTask::kPeriod);
    v_ = 0.2 * u;
    ++steps_;
    for (std::size_t b = 0; b < 2; ++b) {
      results[b] = StepResult{track_reward(targets_[b] - p_, v_), false, false};
      if (steps_ % (b == 0 ? 40 : 50) == 0) {
        targets_[b] = rng_.uniform(-1.0, 1.0);
        results[b].irrelevant = true;
      }
    }
    observe();
  }
  bool veto(std::span<const double> proposed, std::span<double> actual) override {
    if (!vetoing || std::abs(proposed[0]) <= 0.9) return false;
    actual[0] = 0.0;
    return true;
  }
  double vetoed_reward(int b, std::span<const double> proposed, const StepResult&) const override {
    return track_reward(targets_[static_cast<std::size_t>(b)] - p_, 0.2 * proposed[0]);
  }
  double error(int b) const { return std::abs(targets_[static_cast<std::size_t>(b)] - p_); }

 private:
  void observe() {
    for (std::size_t b = 0; b < 2; ++b) states_[b] = {targets_[b] - p_, v_};
  }
  Rng rng_{1};
  double p_ = 0.0, v_ = 0.0;
  long steps_ = 0;
  std::array<double, 2> targets_{};
  std::array<std::array<double, 2>, 2> states_{};
};

// Proposes a fixed action and records what it is shown.
class Recorder final : public Controller {
 public:
  explicit Recorder(double u) : u_(u) {}
  int acts = 0, observed = 0, vetoed = 0, invalid = 0;
  std::vector<double> actions, first_components;
  double last_proposed_reward = 0.0;
  void act(std::span<const double> state, std::span<double> action) override {
    ++acts;
    first_components.push_back(state[0]);
    action[0] = u_;
  }
  void observe(std::span<const double>, std::span<const double> action, std::span<const double>,
               const StepResult&, bool valid) override {
    ++observed;
    if (!valid) ++invalid;
    actions.push_back(action[0]);
  }
  void observe_vetoed(std::span<const double> s, std::span<const double>, std::span<const double> actual,
                      std::span<const double> n, const StepResult& r, double proposed_reward,
                      bool valid) override {
    ++vetoed;
    last_proposed_reward = proposed_reward;
    observe(s, actual, n, r, valid);
  }

 private:
  double u_;
};

TEST(ControlLoop, TheArbitersBehaviourActsAndEveryBehaviourObserves) {
  TwoTargets plant;
  plant.reset(3);
  Recorder a(0.5), b(-0.3);
  int step = 0;
  ControlLoop loop(plant, {&a, &b}, [&step](const Plant&) { return step++ % 2; });
  std::vector<double> executed;
  for (int i = 0; i < 10; ++i) {
    const double b_error = plant.state(1)[0];
    const int driver = loop.step();
    EXPECT_EQ(driver, i % 2);
    executed.push_back(driver == 0 ? 0.5 : -0.3);
    if (driver == 1) {
      EXPECT_EQ(b.first_components.back(), b_error);  // acts on its own state
    }
  }
  EXPECT_EQ(a.acts, 5);
  EXPECT_EQ(b.acts, 5);
  EXPECT_EQ(a.observed, 10);  // both learn from every step, whoever drove it
  EXPECT_EQ(b.observed, 10);
  EXPECT_EQ(a.actions, executed);
  EXPECT_EQ(b.actions, executed);
  const auto& c = loop.counts();
  EXPECT_EQ(c.steps, 10u);
  EXPECT_EQ(c.driven, (std::vector<std::uint64_t>{5, 5}));
  EXPECT_EQ(c.invalid[0], 0u);
  EXPECT_EQ(c.invalid[1], static_cast<std::uint64_t>(b.invalid));
}

TEST(ControlLoop, WithoutSharingOnlyTheDriverObservesItsSteps) {
  TwoTargets plant;
  plant.reset(3);
  Recorder a(0.5), b(-0.3);
  int step = 0;
  ControlLoop loop(plant, {&a, &b}, [&step](const Plant&) { return step++ < 3 ? 0 : 1; }, false,
                   ControlLoop::Sharing::driver_only);
  for (int i = 0; i < 5; ++i) loop.step();
  EXPECT_EQ(a.observed, 3);
  EXPECT_EQ(b.observed, 2);
  EXPECT_EQ(a.actions, (std::vector<double>{0.5, 0.5, 0.5}));
  EXPECT_EQ(b.actions, (std::vector<double>{-0.3, -0.3}));
}

TEST(ControlLoop, ValidityAndIrrelevanceArePerBehaviour) {
  TwoTargets plant;
  plant.reset(5);
  Recorder a(1.0), b(0.0);
  ControlLoop loop(plant, {&a, &b});  // no arbiter: behaviour 0 drives
  int b_invalid = 0;
  for (int i = 0; i < 200; ++i) {
    if (!plant.state_valid(1)) ++b_invalid;
    loop.step();
  }
  const auto& c = loop.counts();
  EXPECT_EQ(c.driven, (std::vector<std::uint64_t>{200, 0}));
  EXPECT_EQ(b.acts, 0);
  EXPECT_EQ(c.irrelevant, (std::vector<std::uint64_t>{5, 4}));  // A every 40 steps, B every 50
  EXPECT_EQ(c.invalid[1], static_cast<std::uint64_t>(b_invalid));
  EXPECT_GT(b_invalid, 0);  // driving at full speed takes B out of view
  EXPECT_EQ(b.invalid, b_invalid);
}

TEST(ControlLoop, OnlyTheDriverObservesItsVetoedProposal) {
  TwoTargets plant;
  plant.vetoing = true;
  plant.reset(2);
  Recorder a(1.0), b(0.2);
  ControlLoop loop(plant, {&a, &b});
  loop.step();
  EXPECT_EQ(loop.counts().vetoed, 1u);
  EXPECT_EQ(a.vetoed, 1);
  EXPECT_EQ(b.vetoed, 0);
  EXPECT_EQ(a.actions, std::vector<double>{0.0});  // held still
  EXPECT_EQ(b.actions, std::vector<double>{0.0});
  EXPECT_DOUBLE_EQ(a.last_proposed_reward, track_reward(plant.state(0)[0], 0.2));
}

TEST(ControlLoop, BadConfigurationsAreRefused) {
  TwoTargets plant;
  plant.reset(1);
  Recorder a(0.0);
  EXPECT_THROW(ControlLoop(plant, {&a}), std::invalid_argument);
  EXPECT_THROW(ControlLoop(plant, {&a, nullptr}), std::invalid_argument);
  ControlLoop loop(plant, {&a, &a}, [](const Plant&) { return 2; });
  EXPECT_THROW(loop.step(), std::out_of_range);
}

// Delays apply to every behaviour's sensing alike, and the pending commands
// (the actuators are shared) follow each behaviour's observation.
TEST(DelayedPlant, DelaysEveryBehavioursReadingAndSharesThePendingCommands) {
  TwoTargets plant, reference;
  Delays d;
  d.sensing = 1;
  DelayedPlant delayed(plant, d);
  delayed.reset(8);
  reference.reset(8);
  ASSERT_EQ(delayed.state_size(0), 3);
  ASSERT_EQ(delayed.state_size(1), 3);
  EXPECT_FALSE(delayed.state_valid(0));
  EXPECT_FALSE(delayed.state_valid(1));
  std::vector<StepResult> results(2), expected(2);
  const std::vector<double> u{0.5};
  for (int t = 1; t <= 5; ++t) {
    std::vector<std::vector<double>> before{{reference.state(0).begin(), reference.state(0).end()},
                                            {reference.state(1).begin(), reference.state(1).end()}};
    const bool b_valid = reference.state_valid(1);
    const std::vector<StepResult> previous = expected;
    reference.step(u, expected);
    delayed.step(u, results);
    for (int b = 0; b < 2; ++b) {
      const auto s = delayed.state(b);
      EXPECT_EQ(s[0], before[static_cast<std::size_t>(b)][0]) << t;  // one step old
      EXPECT_EQ(s[1], before[static_cast<std::size_t>(b)][1]) << t;
      EXPECT_EQ(s[2], 0.5) << t;                                     // the command not yet seen
      EXPECT_EQ(results[static_cast<std::size_t>(b)].reward,
                t == 1 ? 0.0 : previous[static_cast<std::size_t>(b)].reward);
    }
    EXPECT_TRUE(delayed.state_valid(0));
    EXPECT_EQ(delayed.state_valid(1), b_valid);
  }
  Recorder a(0.1), b(0.0);
  ControlLoop loop(delayed, {&a, &b});
  for (int i = 0; i < 3; ++i) loop.step();
  EXPECT_EQ(a.observed, 3);
  EXPECT_EQ(b.observed, 3);
}

// Learning from other behaviours (§6.6): a hand-coded controller tracks A for
// 3000 steps while B's learner only watches; then B drives for 1000 steps.
// Mean |B - p| over those, against a random controller and against the same
// learner meeting B only when it must drive (seeds 4-7 gave 0.08-0.18 after
// watching, 0.23-22.8 without, 1.17 random).
double error_while_b_drives(Controller& b_controller, bool learner_watches_first) {
  TwoTargets plant;
  plant.reset(11);
  TrackBaseline a_hand_coded;
  int step = 0;
  const int watch = learner_watches_first ? 3000 : 0;
  ControlLoop loop(plant, {&a_hand_coded, &b_controller},
                     [&](const Plant&) { return step++ < watch ? 0 : 1; });
  double error = 0.0;
  for (int i = 0; i < watch + 1000; ++i) {
    loop.step();
    if (i >= watch) error += plant.error(1);
  }
  return error / 1000;
}

TEST(ControlLoop, ABehaviourLearnsFromStepsAnotherBehaviourDrove) {
  LearnerParameters p;
  p.seed = 4;
  LearnerController learner(2, 1, p);
  const double learned = error_while_b_drives(learner, true);
  RandomController random(4);
  const double chance = error_while_b_drives(random, false);
  EXPECT_GT(learner.client().stats().learned, 2500u);  // it learned while A drove
  EXPECT_LT(learned, 0.3 * chance) << "learned " << learned << ", random " << chance;
  LearnerController fresh(2, 1, p);  // the same learner meeting B only when it must drive
  const double unprepared = error_while_b_drives(fresh, false);
  EXPECT_LT(learned, unprepared) << "watching A's steps did not help B";
  std::printf("mean |B - p| while B drives: %.3f after watching, %.3f without, %.3f random\n", learned,
              unprepared, chance);
}

}  // namespace
}  // namespace wirefit::sim
