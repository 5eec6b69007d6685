#include "wirefit/sim/cartpole.hpp"

#include <algorithm>
#include <cmath>

namespace wirefit::sim {
namespace {

using C = CartPoleConstants;

double sgn(double v) noexcept { return static_cast<double>((v > 0.0) - (v < 0.0)); }

}  // namespace

CartPoleAccelerations cartpole_accelerations(const CartPoleState& s, double force) noexcept {
  // Eq 4.3.
  const double total = C::cart_mass + C::pole_mass;
  const double sin_t = std::sin(s.theta), cos_t = std::cos(s.theta);
  const double ml = C::pole_mass * C::half_length;
  const double theta_ddot =
      (C::g * sin_t +
       cos_t * ((-force - ml * s.theta_dot * s.theta_dot * sin_t + C::cart_friction * sgn(s.x_dot)) /
                total) -
       C::pole_friction * s.theta_dot / ml) /
      (C::half_length * (4.0 / 3.0 - C::pole_mass * cos_t * cos_t / total));
  const double x_ddot =
      (force + ml * (s.theta_dot * s.theta_dot * sin_t - theta_ddot * cos_t) -
       C::cart_friction * sgn(s.x_dot)) /
      total;
  return {x_ddot, theta_ddot};
}

CartPoleState cartpole_step(const CartPoleState& s, double force) noexcept {
  const CartPoleAccelerations a = cartpole_accelerations(s, force);
  const double dt = C::time_step;
  return {s.x + dt * s.x_dot, s.x_dot + dt * a.x_ddot, s.theta + dt * s.theta_dot,
          s.theta_dot + dt * a.theta_ddot};
}

void CartPoleTask::reset(std::uint64_t seed) {
  rng_.reseed(seed);
  begin_attempt();
}

void CartPoleTask::begin_attempt() {
  const double d = start_spread;
  set_physical({rng_.uniform(-d, d), rng_.uniform(-d, d), rng_.uniform(-d, d), rng_.uniform(-d, d)});
}

void CartPoleTask::set_physical(const CartPoleState& s) noexcept {
  cart_ = s;
  failed_ = false;
  observe();
}

void CartPoleTask::observe() noexcept {
  observation_ = {cart_.x / half_track_, cart_.x_dot / kVelocityScale, cart_.theta / C::max_angle,
                  cart_.theta_dot / kRateScale};
}

StepResult CartPoleTask::step(std::span<const double> action) {
  last_force_ = C::max_force * std::clamp(action[0], -1.0, 1.0);
  cart_ = cartpole_step(cart_, last_force_);
  observe();
  // §4.5.1: failure past 12 degrees or at the track ends; reward 0 until then, -1 at failure.
  failed_ = std::abs(cart_.theta) > C::max_angle || std::abs(cart_.x) > half_track_;
  StepResult r;
  r.reward = failed_ ? -1.0 : 0.0;
  r.terminal = failed_;
  return r;
}

void cartpole_mirror(MutableExperience& e) noexcept { negate_experience(e); }

void CartPoleBaseline::act(std::span<const double> state, std::span<double> action) {
  // Linear feedback on the scaled state: push the cart under the falling pole,
  // with a weak pull back toward the centre of the track.
  const auto s = state;
  action[0] = std::clamp(0.4 * s[0] + 0.8 * s[1] + 1.0 * s[2] + 2.0 * s[3], -1.0, 1.0);
}

RunResult run_cartpole_protocol(Controller& controller, const CartPoleProtocol& protocol,
                                std::uint64_t seed, const Progress& progress,
                                const Trace& trace) {
  CartPoleTask plant(protocol.track_length);
  DelayedPlant task(plant, protocol.delays);
  task.reset(seed);
  ControlLoop loop(task, controller, protocol.realtime);
  RunResult run;
  long spent = 0;
  int balanced = 0, first_balanced = 0, balanced_after_first = 0;
  bool cut = false;
  while (static_cast<int>(run.series.size()) < protocol.attempts && spent < protocol.step_budget) {
    int steps = 0;
    bool ended = false;  // the pole fell or the attempt reached max_steps
    while (!ended && spent < protocol.step_budget) {
      loop.step();
      const StepResult& r = loop.result();
      // With a sensing delay the fall is seen late; the steps after it do not count.
      if (task.plant_stepped()) {
        ++steps;
        ++spent;
        if (trace) {
          const CartPoleState& c = plant.physical();
          const std::array<double, 6> row{static_cast<double>(run.series.size() + 1), c.x, c.x_dot,
                                          c.theta, c.theta_dot, plant.last_force()};
          trace(row);
        }
      }
      ended = r.terminal || steps == protocol.max_steps;
    }
    cut = !ended;  // the budget ran out inside this attempt
    run.series.push_back(steps);
    if (steps == protocol.max_steps) {
      ++balanced;
      if (first_balanced == 0) {
        first_balanced = static_cast<int>(run.series.size());
      } else {
        ++balanced_after_first;
      }
    }
    plant.begin_attempt();
    task.restart();
    if (progress) progress(static_cast<int>(run.series.size()), protocol.attempts);
  }
  account(loop.counts(), run);
  const std::size_t n = run.series.size();
  run.score = mean_of(run.series, n > 10 ? n - 10 : 0, n);
  const int after = first_balanced == 0 ? 0 : static_cast<int>(n) - first_balanced;
  run.metrics = {{"attempts", static_cast<double>(n)},
                 {"balanced_attempts", balanced},
                 {"first_balanced_attempt", first_balanced},
                 {"balanced_after_first_fraction",
                  after > 0 ? static_cast<double>(balanced_after_first) / after : 0.0},
                 {"last_attempt_cut_by_budget", cut ? 1.0 : 0.0},
                 {"max_steps", protocol.max_steps}};
  return run;
}

}  // namespace wirefit::sim
