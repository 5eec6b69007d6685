#include "wirefit/sim/boat.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <numbers>

namespace wirefit::sim {

const char* boat_integration_name(BoatIntegration integration) noexcept {
  switch (integration) {
    case BoatIntegration::explicit_euler: return "explicit";
    case BoatIntegration::semi_implicit: return "semi-implicit";
    case BoatIntegration::world_momentum: return "world-momentum";
  }
  return "unknown";
}

bool parse_boat_integration(std::string_view text, BoatIntegration& out) noexcept {
  for (auto i : {BoatIntegration::explicit_euler, BoatIntegration::semi_implicit,
                 BoatIntegration::world_momentum}) {
    if (text == boat_integration_name(i)) {
      out = i;
      return true;
    }
  }
  return false;
}

namespace {

// Eq 3.7: theta'' = 0.1 (A - B) - 0.15 theta'.
double yaw_acceleration(double yaw_rate, double a, double b) noexcept { return 0.1 * (a - b) - 0.15 * yaw_rate; }

}  // namespace

double boat_turn(double yaw_rate, double a, double b, BoatIntegration integration) noexcept {
  if (integration == BoatIntegration::explicit_euler) return yaw_rate;
  return yaw_rate + yaw_acceleration(yaw_rate, a, b);  // the new yaw rate
}

BoatState boat_step(const BoatState& s, double a, double b, BoatIntegration integration) noexcept {
  BoatState n = s;
  // Eq 3.7 in body-fixed coordinates, time step 1.
  const double surge_acceleration = 0.1 * (a + b) - 0.15 * s.surge;
  const double sway_acceleration = -0.15 * s.sway;
  n.yaw_rate = s.yaw_rate + yaw_acceleration(s.yaw_rate, a, b);
  n.surge = s.surge + surge_acceleration;
  n.sway = s.sway + sway_acceleration;
  n.last_a = a;
  n.last_b = b;
  switch (integration) {
    case BoatIntegration::explicit_euler: {
      const double c = std::cos(s.heading), si = std::sin(s.heading);
      n.x = s.x + s.surge * c - s.sway * si;
      n.y = s.y + s.surge * si + s.sway * c;
      n.heading = s.heading + s.yaw_rate;
      break;
    }
    case BoatIntegration::semi_implicit: {
      n.heading = s.heading + n.yaw_rate;
      const double c = std::cos(n.heading), si = std::sin(n.heading);
      n.x = s.x + n.surge * c - n.sway * si;
      n.y = s.y + n.surge * si + n.sway * c;
      break;
    }
    case BoatIntegration::world_momentum: {
      // The velocity after the accelerations, as a world-frame vector.
      const double c = std::cos(s.heading), si = std::sin(s.heading);
      const double vx = n.surge * c - n.sway * si, vy = n.surge * si + n.sway * c;
      n.x = s.x + vx;
      n.y = s.y + vy;
      n.heading = s.heading + n.yaw_rate;
      // The same world velocity in the turned body frame.
      const double c2 = std::cos(n.heading), s2 = std::sin(n.heading);
      n.surge = vx * c2 + vy * s2;
      n.sway = -vx * s2 + vy * c2;
      break;
    }
  }
  return n;
}

double boat_reward(double distance, double a, double b, double last_a, double last_b) noexcept {
  return -0.5 * distance - 0.5 * (a * a + b * b) -
         2.0 * ((a - last_a) * (a - last_a) + (b - last_b) * (b - last_b));  // Eq 3.8
}

void BoatTask::reset(std::uint64_t seed) {
  rng_.reseed(seed);
  boat_ = BoatState{};
  target_ = 0;
  steps_in_target_ = 0;
  new_target();
}

void BoatTask::new_target() {
  // §4.2: "place targets one unit away from the simulated boat in a random direction".
  const double direction = rng_.uniform(0.0, 2.0 * std::numbers::pi);
  boat_.target_x = boat_.x + std::cos(direction);
  boat_.target_y = boat_.y + std::sin(direction);
  observe();
}

double BoatTask::distance_to_target() const noexcept {
  return std::hypot(boat_.target_x - boat_.x, boat_.target_y - boat_.y);
}

void BoatTask::observe() noexcept {
  const double dx = boat_.target_x - boat_.x, dy = boat_.target_y - boat_.y;
  const double c = std::cos(boat_.heading), s = std::sin(boat_.heading);
  observation_ = {dx * c + dy * s, -dx * s + dy * c, boat_.surge, boat_.sway, boat_.yaw_rate,
                  boat_.last_a, boat_.last_b};
}

StepResult BoatTask::step(std::span<const double> action) {
  const double a = std::clamp(action[0], -1.0, 1.0), b = std::clamp(action[1], -1.0, 1.0);
  const BoatState before = boat_;
  boat_ = boat_step(boat_, a, b, integration_);
  observe();
  StepResult r;
  last_distance_ = distance_to_target();
  last_target_ = target_;
  r.reward = boat_reward(last_distance_, a, b, before.last_a, before.last_b);
  if (++steps_in_target_ == steps_per_target_) {
    steps_in_target_ = 0;
    ++target_;
    new_target();
    r.irrelevant = true;  // the state jumped because the target moved (§5.1)
  }
  return r;
}

void boat_move_target(MutableExperience& e, double dx, double dy, BoatIntegration integration) noexcept {
  e.state[0] += dx;
  e.state[1] += dy;
  // The frame of x_{t+1} is the frame of x_t turned through the step's heading change.
  const double turn = boat_turn(e.state[4], e.action[0], e.action[1], integration);
  const double c = std::cos(turn), s = std::sin(turn);
  e.next_state[0] += dx * c + dy * s;
  e.next_state[1] += -dx * s + dy * c;
  e.reward = boat_reward(std::hypot(e.next_state[0], e.next_state[1]), e.action[0], e.action[1],
                         e.state[5], e.state[6]);
}

void BoatPhantomTargets::apply(MutableExperience& e, Rng& rng) const noexcept {
  if (e.terminal || rng.uniform() >= probability_) return;
  const double distance = rng.uniform(0.0, radius_);
  const double direction = rng.uniform(0.0, 2.0 * std::numbers::pi);
  boat_move_target(e, distance * std::cos(direction), distance * std::sin(direction), integration_);
}

void boat_mirror(MutableExperience& e) noexcept {
  for (auto* x : {&e.state, &e.next_state}) {
    std::span<double>& v = *x;
    v[1] = -v[1];  // target y'
    v[3] = -v[3];  // sway
    v[4] = -v[4];  // yaw rate
    // Previous left and right thrust, then any pending commands (DelayedPlant), in pairs.
    for (std::size_t i = 5; i + 1 < v.size(); i += 2) std::swap(v[i], v[i + 1]);
  }
  std::swap(e.action[0], e.action[1]);
}

BoatBaseline::BoatBaseline(double gain, double limit) : gain_(gain), limit_(limit) {
  if (!(gain > 0.0 && std::isfinite(gain))) {
    throw std::invalid_argument("the boat baseline's gain must be a finite number above 0");
  }
  if (!(limit > 0.0 && limit <= 1.0)) {
    throw std::invalid_argument("the boat baseline's thrust limit must be in (0, 1]");
  }
}

void BoatBaseline::act(std::span<const double> state, std::span<double> action) {
  const auto s = state;
  const double bearing = std::atan2(s[1], s[0]);
  const double distance = std::hypot(s[0], s[1]);
  const double turn = std::clamp(gain_ * (1.5 * bearing - 4.0 * s[4]), -limit_, limit_);
  const double forward =
      std::clamp(gain_ * (0.6 * distance * std::cos(bearing) - 2.0 * s[2]), -limit_, limit_);
  action[0] = std::clamp(forward + turn, -1.0, 1.0);
  action[1] = std::clamp(forward - turn, -1.0, 1.0);
}

}  // namespace wirefit::sim
