#pragma once
/// @file
/// A pendulum swing-up, the Gymnasium task Pendulum-v1 (beyond the thesis):
/// a rigid rod of mass 1 kg and length 1 m on a motor that gives at most
/// 2 N m, too little to lift it straight up; it must swing up and balance.
/// theta'' = 3g/(2l) sin(theta) + 3/(m l^2) u with g = 10, integrated
/// semi-implicitly every 0.05 s (the rate first, clipped to +-8 rad/s, then
/// the angle from the new rate); theta 0 is upright. Cost per step
/// theta^2 + 0.1 theta'^2 + 0.001 u^2 with theta wrapped to [-pi, pi]
/// (at most about 16.3); reward = -cost. Episodes of 200 steps end by time,
/// never terminal. The learner sees what Gymnasium gives an agent:
/// (cos theta, sin theta, theta') in raw units, theta' up to 8, and the
/// raw reward; the action in [-1, 1] is the torque / 2 N m.

#include <array>
#include <cstdint>

#include "wirefit/common/random.hpp"
#include "wirefit/common/replay_transform.hpp"
#include "wirefit/sim/episodes.hpp"
#include "wirefit/sim/protocol.hpp"

namespace wirefit::sim {

struct PendulumConstants {
  static constexpr double g = 10.0, mass = 1.0, length = 1.0;
  static constexpr double time_step = 0.05;   ///< s
  static constexpr double max_speed = 8.0;    ///< rad/s
  static constexpr double max_torque = 2.0;   ///< N m: the action in [-1, 1] scales to it
};

struct PendulumState {
  double theta = 0.0;      ///< rad from upright
  double theta_dot = 0.0;  ///< rad/s
};

/// `x` wrapped to [-pi, pi).
double wrap_angle(double x) noexcept;

/// One step with torque `torque` (N m, clipped to the motor's): the new state and the step's cost.
PendulumState pendulum_step(const PendulumState& s, double torque, double& cost) noexcept;

class PendulumTask final : public Task {
 public:
  static constexpr int kStateSize = 3;
  std::string_view name() const noexcept override { return "pendulum"; }
  int state_size() const noexcept override { return kStateSize; }
  int action_size() const noexcept override { return 1; }
  double control_period() const noexcept override { return PendulumConstants::time_step; }
  /// Seeds the start draws and begins an episode.
  void reset(std::uint64_t seed) override;
  std::span<const double> state() const noexcept override { return observation_; }
  StepResult step(std::span<const double> action) override;

  /// A new episode: theta uniform in [-pi, pi], theta' uniform in [-1, 1] (Gymnasium's).
  void begin_episode();
  const PendulumState& physical() const noexcept { return pendulum_; }
  void set_physical(const PendulumState& s) noexcept;
  double last_torque() const noexcept { return last_torque_; }

 private:
  void observe() noexcept;
  PendulumState pendulum_;
  std::array<double, kStateSize> observation_{};
  Rng rng_{1};
  double last_torque_ = 0.0;
};

/// Mirror image: the plant is symmetric under theta -> -theta, theta' -> -theta', u -> -u
/// (sin and theta' change sign, cos does not).
void pendulum_mirror(MutableExperience& experience) noexcept;

/// A hand-coded swing-up: energy pumping, u = 2 (15 - H) sign(theta') with
/// H = theta'^2 / 2 + 15 cos(theta) (15 upright at rest), then, within
/// about 26 degrees of upright (cos theta > 0.9), the PD law
/// u = -(8 theta + 2 theta') N m, both clipped to the motor.
class PendulumBaseline final : public Controller {
 public:
  void act(std::span<const double> state, std::span<double> action) override;
};

/// The episode protocol (episodes.hpp): 20,000 training steps in episodes of
/// 200, then 10 greedy episodes; the score is their mean return.
using PendulumProtocol = EpisodeProtocol;
RunResult run_pendulum_protocol(Controller& controller, const PendulumProtocol& protocol, std::uint64_t seed,
                                const Progress& progress = {}, const Trace& trace = {});

}  // namespace wirefit::sim
