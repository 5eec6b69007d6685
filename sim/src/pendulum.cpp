#include "wirefit/sim/pendulum.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace wirefit::sim {

using P = PendulumConstants;

double wrap_angle(double x) noexcept {
  constexpr double two_pi = 2.0 * std::numbers::pi;
  double y = std::fmod(x + std::numbers::pi, two_pi);
  if (y < 0.0) y += two_pi;
  return y - std::numbers::pi;
}

PendulumState pendulum_step(const PendulumState& s, double torque, double& cost) noexcept {
  const double u = std::clamp(torque, -P::max_torque, P::max_torque);
  const double a = wrap_angle(s.theta);
  cost = a * a + 0.1 * s.theta_dot * s.theta_dot + 0.001 * u * u;
  PendulumState n;
  // Semi-implicit Euler, as Pendulum-v1: the rate from the old state, the angle from the new rate.
  const double accel = 3.0 * P::g / (2.0 * P::length) * std::sin(s.theta) + 3.0 / (P::mass * P::length * P::length) * u;
  n.theta_dot = std::clamp(s.theta_dot + accel * P::time_step, -P::max_speed, P::max_speed);
  n.theta = s.theta + n.theta_dot * P::time_step;
  return n;
}

void PendulumTask::reset(std::uint64_t seed) {
  rng_ = Rng(seed);
  begin_episode();
}

void PendulumTask::begin_episode() {
  pendulum_.theta = rng_.uniform(-std::numbers::pi, std::numbers::pi);
  pendulum_.theta_dot = rng_.uniform(-1.0, 1.0);
  last_torque_ = 0.0;
  observe();
}

void PendulumTask::set_physical(const PendulumState& s) noexcept {
  pendulum_ = s;
  observe();
}

void PendulumTask::observe() noexcept {
  observation_ = {std::cos(pendulum_.theta), std::sin(pendulum_.theta), pendulum_.theta_dot};
}

StepResult PendulumTask::step(std::span<const double> action) {
  last_torque_ = P::max_torque * std::clamp(action[0], -1.0, 1.0);
  double cost = 0.0;
  pendulum_ = pendulum_step(pendulum_, last_torque_, cost);
  observe();
  StepResult r;
  r.reward = -cost;
  return r;
}

void pendulum_mirror(MutableExperience& e) noexcept {
  for (std::span<double> s : {e.state, e.next_state}) {
    if (s.size() < 3) continue;
    s[1] = -s[1];
    s[2] = -s[2];
  }
  for (double& a : e.action) a = -a;
}

void PendulumBaseline::act(std::span<const double> state, std::span<double> action) {
  const double theta = std::atan2(state[1], state[0]), rate = state[2];
  double u = 0.0;
  if (state[0] > 0.9) {
    u = -(8.0 * theta + 2.0 * rate);
  } else {
    const double energy = 0.5 * rate * rate + 15.0 * state[0];  // 15 = 3g/(2l): upright at rest
    u = 2.0 * (15.0 - energy) * (rate >= 0.0 ? 1.0 : -1.0);
  }
  action[0] = std::clamp(u / P::max_torque, -1.0, 1.0);
}

RunResult run_pendulum_protocol(Controller& controller, const PendulumProtocol& protocol, std::uint64_t seed,
                                const Progress& progress, const Trace& trace) {
  PendulumTask plant;
  return run_episodes(
      plant, [&plant] { plant.begin_episode(); }, controller, protocol, seed, progress, trace,
      [&plant](int episode, const Trace& write) {
        const PendulumState& p = plant.physical();
        const std::array<double, 4> row{static_cast<double>(episode), wrap_angle(p.theta), p.theta_dot,
                                        plant.last_torque()};
        write(row);
      });
}

}  // namespace wirefit::sim
