#include "wirefit/sim/swingup.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace wirefit::sim {

using S = SwingUpConstants;
using C = CartPoleConstants;

CartPoleState swingup_step(const CartPoleState& s, double force) noexcept {
  const double f = std::clamp(force, -C::max_force, C::max_force);
  const double dt = S::time_step / S::substeps;
  CartPoleState n = s;
  for (int i = 0; i < S::substeps; ++i) {
    const CartPoleAccelerations a = cartpole_accelerations(n, f);  // Eq 4.3
    n.x_dot += dt * a.x_ddot;
    n.theta_dot += dt * a.theta_ddot;
    n.x += dt * n.x_dot;
    n.theta += dt * n.theta_dot;
    if (std::abs(n.x) > S::half_track) {  // an inelastic wall
      n.x = std::copysign(S::half_track, n.x);
      n.x_dot = 0.0;
    }
  }
  return n;
}

void SwingUpTask::reset(std::uint64_t seed) {
  rng_ = Rng(seed);
  begin_episode();
}

void SwingUpTask::begin_episode() {
  set_physical({rng_.uniform(-0.1, 0.1), 0.0, std::numbers::pi + rng_.uniform(-0.1, 0.1), 0.0});
  upright_ = 0;
}

void SwingUpTask::set_physical(const CartPoleState& s) noexcept {
  cart_ = s;
  observation_ = {cart_.x, cart_.x_dot, std::cos(cart_.theta), std::sin(cart_.theta), cart_.theta_dot};
}

StepResult SwingUpTask::step(std::span<const double> action) {
  const double u = std::clamp(action[0], -1.0, 1.0);
  set_physical(swingup_step(cart_, C::max_force * u));
  upright_ = observation_[2] >= std::cos(C::max_angle) ? upright_ + 1 : 0;
  const double x = cart_.x / S::half_track;
  StepResult r;
  r.reward = observation_[2] - S::position_cost * x * x - S::effort_cost * u * u;
  return r;
}

void SwingUpBaseline::act(std::span<const double> state, std::span<double> action) {
  const double x = state[0], v = state[1], c = state[2], s = state[3], w = state[4];
  const double theta = std::atan2(s, c);  // from upright, in (-pi, pi]
  double force = 0.0;
  if (c > std::cos(25.0 * std::numbers::pi / 180.0)) {
    // Balance: push toward the side the pole leans, the cart kept near the centre.
    force = 60.0 * theta + 10.0 * w + 1.5 * x + 3.0 * v;
  } else {
    // Pump: the pole's energy relative to upright (0 there, -2 m g l at the bottom).
    const double ml = C::pole_mass * C::half_length;
    const double energy = 0.5 * (4.0 / 3.0) * ml * C::half_length * w * w + ml * C::g * (c - 1.0);
    const double along = w * c;
    force = 40.0 * energy * (along > 0.0 ? 1.0 : -1.0) / (2.0 * ml * C::g) * C::max_force - 2.0 * x - 1.0 * v;
  }
  action[0] = std::clamp(force / C::max_force, -1.0, 1.0);
}

RunResult run_swingup_protocol(Controller& controller, const SwingUpProtocol& protocol, std::uint64_t seed,
                               const Progress& progress, const Trace& trace) {
  SwingUpTask plant;
  int balanced = 0, evaluated = 0;
  const int training_episodes = static_cast<int>(std::max<long>(1, protocol.train_steps / protocol.episode_steps));
  int episode_index = 0;
  RunResult run = run_episodes(
      plant,
      [&] {
        if (++episode_index > training_episodes) {
          ++evaluated;
          if (plant.upright_steps() >= S::balanced_steps) ++balanced;
        }
        plant.begin_episode();
      },
      controller, protocol, seed, progress, trace,
      [&plant](int episode, const Trace& write) {
        const CartPoleState& s = plant.physical();
        const std::array<double, 4> row{static_cast<double>(episode), s.x, s.theta, s.theta_dot};
        write(row);
      });
  run.metrics.push_back({"balanced_episodes", static_cast<double>(balanced)});
  (void)evaluated;
  return run;
}

}  // namespace wirefit::sim
