#pragma once
/// @file
/// One-degree-of-freedom tracking (Appendix A, Figs A.1 and A.2): velocity
/// control of an object, dp/dt = 0.2 u. The state is the position error and
/// the object's velocity; the reward penalises both,
///   r = -0.9 |target - p| - 0.1 |dp/dt|   (the gains of Fig A.1);
/// the target jumps to a random position at random times, and learning is
/// disabled across the jump (an irrelevant transition, §5.1).

#include <array>
#include <cstdint>

#include "wirefit/common/random.hpp"
#include "wirefit/common/replay_transform.hpp"
#include "wirefit/sim/protocol.hpp"

namespace wirefit::sim {

/// dp/dt = 0.2 u, one explicit Euler step of length dt.
double track_step(double position, double u, double dt) noexcept;

/// The Fig A.1 reward for the error and velocity after a step.
double track_reward(double error, double velocity) noexcept;

class TrackTask final : public Task {
 public:
  static constexpr int kStateSize = 2;
  static constexpr double kPeriod = 0.5;   ///< control period, s
  /// Targets are uniform in [-1, 1] and hold for a uniform number of steps in [min_hold, max_hold].
  /// With `limit` > 0 a safety system vetoes any action that would move the
  /// object beyond +-limit (further out than it is) and holds it still instead.
  TrackTask(int min_hold = 20, int max_hold = 60, double limit = 0.0)
      : min_hold_(min_hold), max_hold_(max_hold), limit_(limit) {}

  std::string_view name() const noexcept override { return "track1d"; }
  int state_size() const noexcept override { return kStateSize; }
  int action_size() const noexcept override { return 1; }
  double control_period() const noexcept override { return kPeriod; }
  void reset(std::uint64_t seed) override;
  std::span<const double> state() const noexcept override { return observation_; }
  StepResult step(std::span<const double> action) override;
  bool veto(std::span<const double> proposed, std::span<double> actual) override;
  /// Eq 5.4: -0.9 |error after the held step| - 0.1 |0.2 u_proposed|, below the
  /// held step's reward whenever the proposed action moves (Eq 5.5).
  double vetoed_reward(std::span<const double> proposed, const StepResult& executed) const override;

  double position() const noexcept { return position_; }
  /// dp/dt over the last step (0.2 u, u after saturation).
  double velocity() const noexcept { return velocity_; }
  double target() const noexcept { return target_; }
  /// |target - p| after the last step, before any target jump.
  double last_error() const noexcept { return last_error_; }
  /// The target the last step was scored against.
  double last_target() const noexcept { return last_target_; }

 private:
  void new_target();
  void observe() noexcept;
  int min_hold_, max_hold_;
  double limit_;
  double position_ = 0.0, velocity_ = 0.0, target_ = 0.0, last_error_ = 0.0, last_target_ = 0.0;
  int hold_ = 0;
  std::array<double, kStateSize> observation_{};
  Rng rng_{1};
};

/// Mirror image: error, velocity and action change sign.
void track_mirror(MutableExperience& experience) noexcept;

/// Deadbeat proportional control: the velocity that closes the error in one period.
class TrackBaseline final : public Controller {
 public:
  void act(std::span<const double> state, std::span<double> action) override;
};

/// `steps` control steps; RunResult::series = mean |error| per block of
/// `block` steps; score = mean over the last `scored_blocks` blocks.
struct TrackProtocol {
  int steps = 4000;
  int block = 200;
  int scored_blocks = 5;
  int min_hold = 20, max_hold = 60;
  /// Travel limit: when positive, a safety system vetoes every action that
  /// would move the object beyond +-limit and holds it still instead (§5.4).
  double limit = 0.0;
  bool realtime = false;
  Delays delays;  ///< sensing and actuation delays; scores use the true error
};
RunResult run_track_protocol(Controller& controller, const TrackProtocol& protocol,
                             std::uint64_t seed, const Progress& progress = {},
                                const Trace& trace = {});

}  // namespace wirefit::sim
