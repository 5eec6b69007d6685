// Sensing and actuation delays (DelayedPlant) and safety vetoes (§5.4) in the
// control loop, checked step by step against a plant that records everything.
#include "wirefit/sim/delayed_plant.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "wirefit/sim/controllers.hpp"
#include "wirefit/sim/protocol.hpp"
#include "wirefit/sim/track1d.hpp"

namespace wirefit::sim {
namespace {

// State [steps taken, 10 * steps]; reward = steps; invalid after odd steps;
// irrelevant at step `irrelevant_at`, terminal at `terminal_at`. Records what it is given.
class RecordingPlant final : public Task {
 public:
  int terminal_at = 1000000, irrelevant_at = -1;
  double veto_above = 2.0;  // vetoes actions above this, executing 0.25 instead
  std::vector<double> applied;

  std::string_view name() const noexcept override { return "recording"; }
  int state_size() const noexcept override { return 2; }
  int action_size() const noexcept override { return 1; }
  double control_period() const noexcept override { return 0.01; }
  void reset(std::uint64_t) override {
    steps_ = 0;
    observe();
  }
  std::span<const double> state() const noexcept override { return state_; }
  bool state_valid() const noexcept override { return steps_ % 2 == 0; }
  StepResult step(std::span<const double> action) override {
    applied.push_back(action[0]);
    ++steps_;
    observe();
    StepResult r;
    r.reward = steps_;
    r.irrelevant = steps_ == irrelevant_at;
    r.terminal = steps_ == terminal_at;
    return r;
  }
  bool veto(std::span<const double> proposed, std::span<double> actual) override {
    if (proposed[0] <= veto_above) return false;
    actual[0] = 0.25;
    return true;
  }
  double vetoed_reward(std::span<const double> proposed, const StepResult& executed) const override {
    return executed.reward - proposed[0];
  }
  int steps() const noexcept { return steps_; }

 private:
  void observe() noexcept { state_ = {static_cast<double>(steps_), 10.0 * steps_}; }
  int steps_ = 0;
  std::vector<double> state_{0.0, 0.0};
};

std::vector<double> command(double u) { return {u}; }

// One step of a one-behaviour plant; its result.
StepResult step(Plant& plant, const std::vector<double>& action) {
  StepResult r;
  plant.step(action, std::span<StepResult>(&r, 1));
  return r;
}

TEST(DelayedPlant, ZeroDelaysAreThePlantExactly) {
  RecordingPlant plant, reference;
  DelayedPlant task(plant, Delays{});
  task.reset(1);
  reference.reset(1);
  EXPECT_EQ(task.state_size(0), 2);
  for (int t = 1; t <= 6; ++t) {
    const StepResult a = step(task, command(0.1 * t)), b = reference.step(command(0.1 * t));
    EXPECT_EQ(a.reward, b.reward);
    EXPECT_EQ(std::vector<double>(task.state(0).begin(), task.state(0).end()),
              std::vector<double>(reference.state().begin(), reference.state().end()));
    EXPECT_EQ(task.state_valid(0), reference.state_valid());
    EXPECT_TRUE(task.plant_stepped());
  }
  EXPECT_EQ(plant.applied, reference.applied);
}

TEST(DelayedPlant, SensingDelayDeliversEveryReadingLateAndInOrder) {
  RecordingPlant plant;
  plant.irrelevant_at = 3;
  Delays d;
  d.sensing = 2;
  d.pending_commands_in_state = false;
  DelayedPlant task(plant, d);
  task.reset(1);
  // Nothing sensed yet: the starting observation, marked invalid.
  EXPECT_EQ(task.state(0)[0], 0.0);
  EXPECT_FALSE(task.state_valid(0));
  StepResult r = step(task, command(0.0));
  EXPECT_EQ(task.state(0)[0], 0.0);  // still the fill
  EXPECT_FALSE(task.state_valid(0));
  r = step(task, command(0.0));  // the plant's starting reading arrives
  EXPECT_EQ(task.state(0)[0], 0.0);
  EXPECT_TRUE(task.state_valid(0));
  EXPECT_EQ(r.reward, 0.0);
  for (int t = 3; t <= 8; ++t) {
    r = step(task, command(0.0));
    EXPECT_EQ(plant.steps(), t);
    EXPECT_EQ(task.state(0)[0], t - 2) << t;  // the plant as it was two steps ago
    EXPECT_EQ(task.state(0)[1], 10.0 * (t - 2));
    EXPECT_EQ(r.reward, t - 2);              // with the reward of that reading
    EXPECT_EQ(task.state_valid(0), (t - 2) % 2 == 0);
    EXPECT_EQ(r.irrelevant, t - 2 == 3);     // and its flags
  }
}

TEST(DelayedPlant, TheEndIsSeenLateAndThePlantIsNotSteppedAfterIt) {
  RecordingPlant plant;
  plant.terminal_at = 5;
  Delays d;
  d.sensing = 3;
  DelayedPlant task(plant, d);
  task.reset(1);
  int delivered_at = 0;
  for (int t = 1; t <= 8 && delivered_at == 0; ++t) {
    const StepResult r = step(task, command(0.0));
    EXPECT_EQ(task.plant_stepped(), t <= 5) << t;
    if (r.terminal) delivered_at = t;
  }
  EXPECT_EQ(delivered_at, 8);  // terminated at 5, sensed 3 steps later
  EXPECT_EQ(plant.steps(), 5);
  EXPECT_EQ(task.state(0)[0], 5.0);
  // A new episode on the plant, then restart: the pipelines start empty again.
  plant.reset(2);
  task.restart();
  EXPECT_FALSE(task.state_valid(0));
  step(task, command(0.0));
  EXPECT_TRUE(task.plant_stepped());
  EXPECT_EQ(plant.steps(), 1);
}

TEST(DelayedPlant, ActuationDelayAppliesTheCommandGivenStepsBefore) {
  RecordingPlant plant;
  Delays d;
  d.actuation = 2;
  d.pending_commands_in_state = false;
  DelayedPlant task(plant, d);
  task.reset(1);
  for (int t = 1; t <= 5; ++t) step(task, command(t));
  EXPECT_EQ(plant.applied, (std::vector<double>{0.0, 0.0, 1.0, 2.0, 3.0}));  // rest, then late
  EXPECT_EQ(task.state(0)[0], 5.0);  // sensing is not delayed
  task.restart();                   // pending commands are dropped
  step(task, command(9.0));
  EXPECT_EQ(plant.applied.back(), 0.0);
}

TEST(DelayedPlant, PendingCommandsFollowTheObservationOldestFirst) {
  RecordingPlant plant;
  Delays d;
  d.sensing = 1;
  d.actuation = 1;
  DelayedPlant task(plant, d);
  task.reset(1);
  ASSERT_EQ(task.state_size(0), 4);  // 2 observed + (1 + 1) pending commands of 1 action
  EXPECT_EQ(std::vector<double>(task.state(0).begin(), task.state(0).end()),
            (std::vector<double>{0.0, 0.0, 0.0, 0.0}));
  step(task, command(0.5));
  step(task, command(0.7));
  step(task, command(0.9));
  // Observation of plant step 2 (which executed 0.5); commands 0.7 and 0.9 not yet seen.
  EXPECT_EQ(std::vector<double>(task.state(0).begin(), task.state(0).end()),
            (std::vector<double>{2.0, 20.0, 0.7, 0.9}));
  EXPECT_EQ(plant.applied, (std::vector<double>{0.0, 0.5, 0.7}));
}

// A camera three steps late beside an encoder one step late (or not late):
// each component is read at its own sensor's delay; validity, reward and the
// flags follow the slow sensor.
TEST(DelayedPlant, AFasterSensorsComponentsAreReadAtItsOwnDelay) {
  for (const int fast : {0, 1}) {
    RecordingPlant plant;
    plant.terminal_at = 7;
    Delays d;
    d.sensing = 3;
    d.pending_commands_in_state = false;
    d.faster = {SensorDelay{0, 1, 1, fast}};
    DelayedPlant task(plant, d);
    task.reset(1);
    EXPECT_EQ(task.state(0)[1], 0.0);  // only the starting observation exists
    EXPECT_FALSE(task.state_valid(0));
    for (int t = 1; t <= 12; ++t) {
      const StepResult r = step(task, command(0.0));
      // The plant as each sensor saw it; after its end (step 7) it stays as it was.
      const int slow = std::clamp(t - 3, 0, 7), quick = std::clamp(t - fast, 0, 7);
      EXPECT_EQ(task.state(0)[0], slow) << fast << " " << t;
      EXPECT_EQ(task.state(0)[1], 10.0 * quick) << fast << " " << t;
      EXPECT_EQ(task.state_valid(0), t >= 3 && slow % 2 == 0) << fast << " " << t;
      EXPECT_EQ(r.reward, t <= 10 ? slow : 0.0) << fast << " " << t;
      EXPECT_EQ(r.terminal, t >= 10) << fast << " " << t;  // terminated at 7, sensed at 10
    }
  }
}

TEST(DelayedPlant, BadDelaysAreRefusedWithTheReason) {
  RecordingPlant plant;
  Delays d;
  d.sensing = -1;
  EXPECT_NE(d.validate().find("sensing delay -1"), std::string::npos);
  EXPECT_THROW(DelayedPlant(plant, d), std::invalid_argument);
  d.sensing = 0;
  d.actuation = Delays::kMax + 1;
  EXPECT_NE(d.validate().find("actuation delay"), std::string::npos);
  EXPECT_THROW(DelayedPlant(plant, d), std::invalid_argument);
  // A faster sensor must be faster than the sensing delay and within the observation.
  d.actuation = 0;
  d.sensing = 2;
  d.faster = {SensorDelay{0, 0, 1, 2}};
  EXPECT_NE(d.validate().find("faster sensor's delay 2"), std::string::npos);
  EXPECT_THROW(DelayedPlant(plant, d), std::invalid_argument);
  d.faster = {SensorDelay{0, 1, 2, 1}};  // components 1..2 of a 2-component observation
  EXPECT_TRUE(d.validate().empty());
  try {
    DelayedPlant task(plant, d);
    ADD_FAILURE() << "components outside the observation were accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("components 1..2 of behaviour 0"), std::string::npos) << e.what();
  }
  d.faster = {SensorDelay{1, 0, 1, 1}};  // one behaviour only
  EXPECT_THROW(DelayedPlant(plant, d), std::invalid_argument);
  d.faster = {SensorDelay{0, 0, 0, 1}};
  EXPECT_NE(d.validate().find("count >= 1"), std::string::npos);
}

// A controller that proposes 3 (vetoed) and 1 (allowed) in turn and records
// what the loop tells it.
class Proposer final : public Controller {
 public:
  struct Seen {
    double proposed, actual, reward, proposed_reward;
    bool vetoed;
  };
  std::vector<Seen> seen;
  void act(std::span<const double>, std::span<double> action) override { action[0] = (n_++ % 2 == 0) ? 3.0 : 1.0; }
  void observe(std::span<const double>, std::span<const double> action, std::span<const double>,
               const StepResult& r, bool) override {
    seen.push_back({action[0], action[0], r.reward, 0.0, false});
  }
  void observe_vetoed(std::span<const double>, std::span<const double> proposed,
                      std::span<const double> actual, std::span<const double>, const StepResult& r,
                      double proposed_reward, bool) override {
    seen.push_back({proposed[0], actual[0], r.reward, proposed_reward, true});
  }

 private:
  int n_ = 0;
};

TEST(ControlLoop, AVetoedActionIsReplacedAndObservedWithBothRewards) {
  RecordingPlant plant;
  plant.reset(1);
  Proposer c;
  ControlLoop loop(plant, c);
  for (int i = 0; i < 4; ++i) loop.step();
  EXPECT_EQ(plant.applied, (std::vector<double>{0.25, 1.0, 0.25, 1.0}));
  ASSERT_EQ(c.seen.size(), 4u);
  EXPECT_TRUE(c.seen[0].vetoed);
  EXPECT_EQ(c.seen[0].proposed, 3.0);
  EXPECT_EQ(c.seen[0].actual, 0.25);
  EXPECT_EQ(c.seen[0].reward, 1.0);            // the executed step's reward
  EXPECT_EQ(c.seen[0].proposed_reward, -2.0);  // the plant's Eq 5.4 reward: 1 - 3
  EXPECT_FALSE(c.seen[1].vetoed);
  EXPECT_EQ(c.seen[1].actual, 1.0);
  RunResult run;
  account(loop.counts(), run);
  EXPECT_EQ(run.vetoed, 2u);
  EXPECT_EQ(run.steps, 4u);
}

// A controller that does not handle vetoes learns the executed action (Eq 5.1).
class PlainObserver final : public Controller {
 public:
  std::vector<double> actions;
  void act(std::span<const double>, std::span<double> action) override { action[0] = 3.0; }
  void observe(std::span<const double>, std::span<const double> action, std::span<const double>,
               const StepResult&, bool) override {
    actions.push_back(action[0]);
  }
};

TEST(ControlLoop, ByDefaultAVetoIsObservedAsTheExecutedAction) {
  RecordingPlant plant;
  plant.reset(1);
  PlainObserver c;
  ControlLoop loop(plant, c);
  loop.step();
  EXPECT_EQ(c.actions, std::vector<double>{0.25});
}

TEST(Track1dLimit, VetoesOnlyMovesBeyondTheLimitAndRewardsThemByEq54) {
  TrackTask task(1000, 1000, 0.55);
  task.reset(3);
  std::vector<double> actual{7.0};
  for (int i = 0; i < 4; ++i) {
    EXPECT_FALSE(task.veto(command(1.0), actual));  // each full step moves 0.1
    step(task, command(1.0));
  }
  EXPECT_NEAR(task.position(), 0.4, 1e-12);
  EXPECT_FALSE(task.veto(command(1.0), actual));  // to 0.5: inside the limit
  step(task, command(1.0));
  EXPECT_TRUE(task.veto(command(1.0), actual));   // to 0.6: vetoed, held still
  EXPECT_EQ(actual[0], 0.0);
  EXPECT_FALSE(task.veto(command(0.4), actual));  // to 0.54: allowed
  EXPECT_FALSE(task.veto(command(-1.0), actual)); // back inward: allowed
  const StepResult held = step(task, actual);
  EXPECT_NEAR(task.position(), 0.5, 1e-12);
  const double error = task.target() - task.position();
  EXPECT_DOUBLE_EQ(held.reward, -0.9 * std::abs(error));
  EXPECT_DOUBLE_EQ(task.vetoed_reward(command(1.0), held), -0.9 * std::abs(error) - 0.1 * 0.2);
  EXPECT_LT(task.vetoed_reward(command(1.0), held), held.reward);  // Eq 5.5
  TrackTask free(1000, 1000);
  free.reset(3);
  for (int i = 0; i < 20; ++i) {
    EXPECT_FALSE(free.veto(command(1.0), actual));
    free.step(command(1.0));
  }
}

// Through the learner: every vetoed step learns two experiences (Eq 5.1 and
// Eq 5.4), every other usable step one; the accounts balance exactly.
TEST(Track1dLimit, TheLearnerLearnsBothExperiencesOfEveryVeto) {
  TrackProtocol protocol;
  protocol.steps = 600;
  protocol.limit = 0.3;
  LearnerParameters p;
  p.thinks = 10;
  LearnerController learner(TrackTask::kStateSize, 1, p);
  const RunResult run = run_track_protocol(learner, protocol, 5);
  const ClientStats s = learner.client().stats();
  EXPECT_GT(run.vetoed, 0u);
  EXPECT_GT(s.vetoes, 0u);
  EXPECT_LE(s.vetoes, run.vetoed);  // a veto on an irrelevant step learns nothing
  EXPECT_EQ(s.learned, run.steps - run.irrelevant + s.vetoes);
  EXPECT_EQ(s.rejected[static_cast<int>(Status::irrelevant)], run.irrelevant);
  // A vetoed step's two experiences reach the think thread together, so the
  // same seed learns the same, whatever the threads' timing.
  LearnerController again(TrackTask::kStateSize, 1, p);
  const RunResult rerun = run_track_protocol(again, protocol, 5);
  EXPECT_EQ(rerun.score, run.score);
  EXPECT_EQ(rerun.vetoed, run.vetoed);
  EXPECT_EQ(again.client().stats().vetoes, s.vetoes);
}

// The learner copes with a delay when the pending commands are in its state:
// a short run with a one-step sensing delay still tracks far better than random.
TEST(Track1dDelay, TheLearnerTracksDespiteASensingDelay) {
  TrackProtocol protocol;
  protocol.delays.sensing = 1;
  LearnerParameters p;
  LearnerController learner(TrackTask::kStateSize + protocol.delays.extra_state(1), 1, p);
  const RunResult run = run_track_protocol(learner, protocol, 1);
  RandomController random(1);
  const RunResult r = run_track_protocol(random, protocol, 1);
  EXPECT_EQ(run.invalid, 1u);  // the one step before the first reading arrived
  EXPECT_LT(run.score, 0.3 * r.score) << "learner " << run.score << ", random " << r.score;
}

}  // namespace
}  // namespace wirefit::sim
