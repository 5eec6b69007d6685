#pragma once
/// @file
/// A cart-pole swing-up (beyond the thesis): the cart-pole of §4.5 (Eq 4.3,
/// its footnote's constants, a force of at most 10 N) starts with the pole
/// hanging down and must swing it up and hold it upright, on a track that
/// ends in walls at +-2.4 m (the cart stops against them). Each control
/// period of 0.02 s integrates Eq 4.3 in two semi-implicit Euler substeps of
/// 0.01 s (rates, then positions from the new rates: the explicit step of
/// the balancing task gains energy over a swing). The reward per step is
///   cos theta - 0.1 (x / 2.4)^2 - 0.01 u^2
/// (u the action in [-1, 1]), at most 1 upright at the centre; episodes of
/// 500 steps (10 s) end by time. Episodes start at rest near the bottom:
/// theta = pi + uniform(+-0.1), x uniform in +-0.1 m. The learner sees
/// (x, x', cos theta, sin theta, theta') raw, theta from upright.

#include <array>
#include <cstdint>

#include "wirefit/common/random.hpp"
#include "wirefit/sim/cartpole.hpp"
#include "wirefit/sim/episodes.hpp"
#include "wirefit/sim/protocol.hpp"

namespace wirefit::sim {

struct SwingUpConstants {
  static constexpr double half_track = 2.4;   ///< m: the walls
  static constexpr double time_step = 0.02;   ///< s per control period
  static constexpr int substeps = 2;
  static constexpr double position_cost = 0.1, effort_cost = 0.01;
  /// An episode counts as balanced when the pole ends within 12 degrees of
  /// upright and spent its last 100 steps (2 s) there.
  static constexpr int balanced_steps = 100;
};

/// One control period with force `force` (N, clipped to +-10).
CartPoleState swingup_step(const CartPoleState& s, double force) noexcept;

class SwingUpTask final : public Task {
 public:
  static constexpr int kStateSize = 5;
  std::string_view name() const noexcept override { return "swingup"; }
  int state_size() const noexcept override { return kStateSize; }
  int action_size() const noexcept override { return 1; }
  double control_period() const noexcept override { return SwingUpConstants::time_step; }
  void reset(std::uint64_t seed) override;
  std::span<const double> state() const noexcept override { return observation_; }
  StepResult step(std::span<const double> action) override;

  void begin_episode();
  const CartPoleState& physical() const noexcept { return cart_; }
  void set_physical(const CartPoleState& s) noexcept;
  /// Consecutive steps up to now with the pole within 12 degrees of upright.
  int upright_steps() const noexcept { return upright_; }

 private:
  CartPoleState cart_;
  std::array<double, kStateSize> observation_{};
  Rng rng_{1};
  int upright_ = 0;
};

/// A hand-coded swing-up: energy pumping (the force along
/// -sign(theta' cos theta) in proportion to the energy missing, with the
/// cart held near the centre), then a linear balancing law within 25
/// degrees of upright.
class SwingUpBaseline final : public Controller {
 public:
  void act(std::span<const double> state, std::span<double> action) override;
};

/// The episode protocol (episodes.hpp): 50,000 training steps in episodes of
/// 500, then 10 greedy episodes; the score is their mean return, and the run
/// reports how many greedy episodes end balanced.
struct SwingUpProtocol : EpisodeProtocol {
  SwingUpProtocol() {
    train_steps = 50000;
    episode_steps = 500;
  }
};
RunResult run_swingup_protocol(Controller& controller, const SwingUpProtocol& protocol, std::uint64_t seed,
                               const Progress& progress = {}, const Trace& trace = {});

}  // namespace wirefit::sim
