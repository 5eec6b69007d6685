#pragma once
/// @file
/// The cart-pole task (§4.5): balance a pole on a cart on a finite track with
/// pure-delayed reward. Dynamics Eq 4.3 with the constants of its footnote,
/// Euler integration with a time step of 0.02 s; failure when the pole falls
/// past 12 degrees or the cart reaches an end of the 2.4 m track; reward 0
/// until failure, then -1 (terminal).

#include <array>
#include <cstdint>

#include "wirefit/common/random.hpp"
#include "wirefit/common/replay_transform.hpp"
#include "wirefit/sim/protocol.hpp"

namespace wirefit::sim {

struct CartPoleState {
  double x = 0.0, x_dot = 0.0;          ///< cart position (m) and velocity (m/s)
  double theta = 0.0, theta_dot = 0.0;  ///< pole angle from upright (rad) and its rate
};

/// Eq 4.3 footnote.
struct CartPoleConstants {
  static constexpr double g = 9.81;          ///< m/s^2
  static constexpr double cart_mass = 1.0;   ///< m_c, kg
  static constexpr double pole_mass = 0.1;   ///< m_p, kg
  static constexpr double half_length = 0.5; ///< l, m (half the pole)
  static constexpr double cart_friction = 0.0005;   ///< mu_c
  static constexpr double pole_friction = 0.000002; ///< mu_p
  static constexpr double time_step = 0.02;  ///< s, Euler
  static constexpr double max_force = 10.0;  ///< N; the action in [-1, 1] scales to [-10, 10] N
  static constexpr double max_angle = 12.0 * 3.14159265358979323846 / 180.0;  ///< failure angle
};

/// Accelerations of Eq 4.3 for force `force` (N): {x'', theta''}.
struct CartPoleAccelerations {
  double x_ddot, theta_ddot;
};
CartPoleAccelerations cartpole_accelerations(const CartPoleState& s, double force) noexcept;

/// One explicit Euler step of Eq 4.3 (positions from the old rates, rates
/// from the old accelerations).
CartPoleState cartpole_step(const CartPoleState& s, double force) noexcept;

/// The learner sees the scaled state of §4.5.1: x / (track / 2), x' / 1.5 m/s,
/// theta / 12 degrees, theta' / 2 rad/s, and one action, the force / 10 N.
class CartPoleTask final : public Task {
 public:
  explicit CartPoleTask(double track_length = 2.4) : half_track_(track_length / 2.0) {}
  static constexpr int kStateSize = 4;
  static constexpr double kVelocityScale = 1.5, kRateScale = 2.0;
  /// Each attempt starts at rest near the centre: every physical component
  /// uniform in +-start_spread (m, m/s, rad, rad/s).
  static constexpr double start_spread = 0.05;

  std::string_view name() const noexcept override { return "cartpole"; }
  int state_size() const noexcept override { return kStateSize; }
  int action_size() const noexcept override { return 1; }
  double control_period() const noexcept override { return CartPoleConstants::time_step; }
  void reset(std::uint64_t seed) override;
  std::span<const double> state() const noexcept override { return observation_; }
  StepResult step(std::span<const double> action) override;

  /// A new attempt from the start distribution (after a failure or a cap).
  void begin_attempt();
  bool failed() const noexcept { return failed_; }
  /// The force the last step applied (N, after saturation).
  double last_force() const noexcept { return last_force_; }
  const CartPoleState& physical() const noexcept { return cart_; }
  void set_physical(const CartPoleState& s) noexcept;

 private:
  void observe() noexcept;
  double half_track_;
  CartPoleState cart_;
  std::array<double, kStateSize> observation_{};
  Rng rng_{1};
  bool failed_ = false;
  double last_force_ = 0.0;
};

/// Mirror image: the plant is symmetric under x -> -x, theta -> -theta, F -> -F.
void cartpole_mirror(MutableExperience& experience) noexcept;

/// A hand-coded linear state feedback (pole angle and rate, cart position and velocity).
class CartPoleBaseline final : public Controller {
 public:
  void act(std::span<const double> state, std::span<double> action) override;
};

/// Attempts until `attempts` are done or `step_budget` steps are spent; an
/// attempt ends when the pole falls or at `max_steps` (counted as balanced,
/// the thesis's 10,000-step goal). RunResult::series = steps per attempt
/// (Fig 4.12); score = mean steps over the last 10 attempts (higher is better).
struct CartPoleProtocol {
  int attempts = 400;
  int max_steps = 10000;
  long step_budget = 200000;
  double track_length = 2.4;
  bool realtime = false;
  Delays delays;  ///< sensing and actuation delays; an attempt counts the plant's steps
};
RunResult run_cartpole_protocol(Controller& controller, const CartPoleProtocol& protocol,
                                std::uint64_t seed, const Progress& progress = {},
                                const Trace& trace = {});

}  // namespace wirefit::sim
