#include "wirefit/sim/suite.hpp"

#include <array>
#include <stdexcept>

namespace wirefit::sim {
namespace {

/// Score of the first `count` whole units after the passive phase, given
/// `steps_per_unit` (0 when units have no fixed length). Nothing when the
/// passive phase covers the whole run.
void add_after_passive(RunResult& run, const SimOptions& options, long steps_per_unit,
                       std::size_t count) {
  if (options.passive_steps <= 0 || steps_per_unit <= 0) return;
  const auto first = static_cast<std::size_t>((options.passive_steps + steps_per_unit - 1) / steps_per_unit);
  if (first >= run.series.size()) return;
  run.metrics.emplace_back("score_after_passive", mean_of(run.series, first, first + count));
  run.metrics.emplace_back("first_active_unit", static_cast<double>(first + 1));
}

std::string probability_problem(const char* what, double p) {
  if (!(p >= 0.0 && p <= 1.0)) return std::string(what) + " must be a probability in [0, 1]";
  return {};
}

class BoatSpec final : public TaskSpec {
 public:
  std::string_view name() const noexcept override { return "boat"; }
  int state_size() const noexcept override { return BoatTask::kStateSize; }
  int action_size() const noexcept override { return 2; }
  std::string score_name() const override { return "mean_distance_to_target"; }
  std::string score_detail(const SimOptions& o) const override {
    return "mean over targets " + std::to_string(o.boat.score_from) + "-" +
           std::to_string(o.boat.score_to) + " of the mean distance over each target's " +
           std::to_string(o.boat.steps_per_target) + " steps (thesis 4.2)";
  }
  std::string series_name() const override { return "mean_distance"; }
  std::string trace_columns() const override { return "target,x,y,heading,target_x,target_y"; }
  bool lower_is_better() const noexcept override { return true; }
  int units(const SimOptions& o) const noexcept override { return o.boat.targets; }
  std::string unit_name() const override { return "targets"; }
  std::unique_ptr<Controller> baseline(const SimOptions& o) const override {
    return std::make_unique<BoatBaseline>(o.boat_baseline_gain, o.boat_baseline_limit);
  }
  RunResult run(Controller& c, const SimOptions& o, std::uint64_t seed,
                const Progress& progress, const Trace& trace) const override {
    BoatProtocol p = o.boat;
    p.realtime = o.realtime;
    p.delays = o.delays;
    BoatTrace boat_trace;
    if (trace) {
      boat_trace = [&trace](int target, const BoatState& b) {
        const std::array<double, 6> row{static_cast<double>(target + 1), b.x, b.y, b.heading,
                                        b.target_x, b.target_y};
        trace(row);
      };
    }
    RunResult r = run_boat_protocol(c, p, seed, progress, boat_trace);
    add_after_passive(r, o, p.steps_per_target, 5);
    return r;
  }
  RandomlyApplied::Function mirror() const noexcept override { return &boat_mirror; }
  std::unique_ptr<ReplayTransform> phantom_targets(const SimOptions& o) const override {
    return std::make_unique<BoatPhantomTargets>(o.phantom, 1.0, o.boat.integration);
  }

 protected:
  std::string check_task(const SimOptions& o) const override {
    try {
      baseline(o);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return {};
  }
};

class CartPoleSpec final : public TaskSpec {
 public:
  std::string_view name() const noexcept override { return "cartpole"; }
  int state_size() const noexcept override { return CartPoleTask::kStateSize; }
  int action_size() const noexcept override { return 1; }
  std::string score_name() const override { return "steps_before_falling"; }
  std::string score_detail(const SimOptions& o) const override {
    return "mean steps before falling over the last 10 attempts (attempts capped at " +
           std::to_string(o.cartpole.max_steps) + " steps, " + std::to_string(o.cartpole.step_budget) +
           " steps in all; thesis 4.5, Fig 4.12)";
  }
  std::string series_name() const override { return "steps"; }
  std::string trace_columns() const override { return "attempt,x,x_dot,theta,theta_dot,force"; }
  bool lower_is_better() const noexcept override { return false; }
  int units(const SimOptions& o) const noexcept override { return o.cartpole.attempts; }
  std::string unit_name() const override { return "attempts"; }
  std::unique_ptr<Controller> baseline(const SimOptions&) const override {
    return std::make_unique<CartPoleBaseline>();
  }
  RunResult run(Controller& c, const SimOptions& o, std::uint64_t seed,
                const Progress& progress, const Trace& trace) const override {
    CartPoleProtocol p = o.cartpole;
    p.realtime = o.realtime;
    p.delays = o.delays;
    return run_cartpole_protocol(c, p, seed, progress, trace);
  }
  RandomlyApplied::Function mirror() const noexcept override { return &cartpole_mirror; }

 protected:
  std::string check_task(const SimOptions& o) const override {
    if (!(o.cartpole.track_length > 0.0)) return "--track-length must be positive";
    return {};
  }
};

class TrackSpec final : public TaskSpec {
 public:
  std::string_view name() const noexcept override { return "track1d"; }
  int state_size() const noexcept override { return TrackTask::kStateSize; }
  int action_size() const noexcept override { return 1; }
  std::string score_name() const override { return "mean_tracking_error"; }
  std::string score_detail(const SimOptions& o) const override {
    return "mean |target - position| over the last " +
           std::to_string(o.track.scored_blocks * o.track.block) + " of " +
           std::to_string(o.track.steps) + " steps (thesis Appendix A)";
  }
  std::string series_name() const override { return "mean_error"; }
  std::string trace_columns() const override { return "step,target,position,velocity"; }
  bool lower_is_better() const noexcept override { return true; }
  int units(const SimOptions& o) const noexcept override {
    return (o.track.steps + o.track.block - 1) / o.track.block;
  }
  std::string unit_name() const override { return "blocks"; }
  std::unique_ptr<Controller> baseline(const SimOptions&) const override {
    return std::make_unique<TrackBaseline>();
  }
  RunResult run(Controller& c, const SimOptions& o, std::uint64_t seed,
                const Progress& progress, const Trace& trace) const override {
    TrackProtocol p = o.track;
    p.realtime = o.realtime;
    p.delays = o.delays;
    RunResult r = run_track_protocol(c, p, seed, progress, trace);
    add_after_passive(r, o, p.block, 1);
    return r;
  }
  RandomlyApplied::Function mirror() const noexcept override { return &track_mirror; }

 protected:
  std::string check_task(const SimOptions& o) const override {
    if (o.track.min_hold < 1 || o.track.max_hold < o.track.min_hold) {
      return "target hold times need 1 <= min <= max";
    }
    return {};
  }
};

const BoatSpec kBoat;
const CartPoleSpec kCartPole;
const TrackSpec kTrack;
const std::array<const TaskSpec*, 3> kTasks{&kBoat, &kCartPole, &kTrack};

}  // namespace

std::unique_ptr<TransformChain> TaskSpec::transforms(const SimOptions& o) const {
  auto chain = std::make_unique<TransformChain>();
  if (o.phantom > 0.0) chain->add(phantom_targets(o));
  if (o.mirror > 0.0) chain->add(std::make_unique<RandomlyApplied>(mirror(), o.mirror));
  if (chain->empty()) chain.reset();
  return chain;
}

std::string TaskSpec::check(const SimOptions& o) const {
  if (auto e = probability_problem("--phantom", o.phantom); !e.empty()) return e;
  if (o.phantom > 0.0 && phantom_targets(o) == nullptr) {
    return "--phantom needs a task with a target (boat)";
  }
  if (auto e = probability_problem("--mirror", o.mirror); !e.empty()) return e;
  if (auto e = o.delays.validate(); !e.empty()) return e;
  return check_task(o);
}

const TaskSpec* find_task(std::string_view name) noexcept {
  for (const TaskSpec* t : kTasks) {
    if (t->name() == name) return t;
  }
  return nullptr;
}

std::vector<std::string_view> task_names() {
  std::vector<std::string_view> names;
  for (const TaskSpec* t : kTasks) names.push_back(t->name());
  return names;
}

void PassiveThenActive::act(std::span<const double> state, std::span<double> action) {
  if (passive() && !evaluating_) {
    teacher_.act(state, action);
    if (exploration_ > 0.0 && rng_.uniform() < exploration_) {
      for (double& a : action) a = rng_.uniform(-1.0, 1.0);
    }
  } else {
    learner_.act(state, action);
  }
}

void PassiveThenActive::set_evaluating(bool on) {
  evaluating_ = on;
  learner_.set_evaluating(on);
}

void PassiveThenActive::observe(std::span<const double> state, std::span<const double> action,
                                std::span<const double> next_state, const StepResult& result,
                                bool state_valid) {
  if (evaluating_) return;
  // Off-policy: the learner learns from the action actually taken, whoever chose it.
  learner_.observe(state, action, next_state, result, state_valid);
  teacher_.observe(state, action, next_state, result, state_valid);
  ++steps_;
}

void PassiveThenActive::observe_vetoed(std::span<const double> state,
                                       std::span<const double> proposed,
                                       std::span<const double> actual,
                                       std::span<const double> next_state, const StepResult& result,
                                       double proposed_reward, bool state_valid) {
  if (evaluating_) return;
  learner_.observe_vetoed(state, proposed, actual, next_state, result, proposed_reward, state_valid);
  teacher_.observe_vetoed(state, proposed, actual, next_state, result, proposed_reward, state_valid);
  ++steps_;
}

}  // namespace wirefit::sim
