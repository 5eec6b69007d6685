#pragma once
/// @file
/// A mountain car with a sparse goal (beyond the thesis; Gymnasium's
/// MountainCarContinuous-v0): an underpowered car in a valley must rock back
/// and forth to climb the right-hand hill. Per step, with the force
/// u in [-1, 1],
///   v' = clip(v + 0.0015 u - 0.0025 cos(3 x), -0.07, 0.07),
///   x' = clip(x + v', -1.2, 0.6)   (v' = 0 where the car meets the left wall),
/// the reward is -0.1 u^2, plus 100 when x' >= 0.45 with v' >= 0, which ends
/// the episode (terminal). Episodes start at rest with x uniform in
/// [-0.6, -0.4] and end by time after 999 steps. Doing nothing scores 0;
/// reaching the flag once is worth about 90. The learner sees (x, v) raw.

#include <array>
#include <cstdint>

#include "wirefit/common/random.hpp"
#include "wirefit/sim/episodes.hpp"
#include "wirefit/sim/protocol.hpp"

namespace wirefit::sim {

struct MountainCarConstants {
  static constexpr double min_position = -1.2, max_position = 0.6, goal_position = 0.45;
  static constexpr double max_speed = 0.07, power = 0.0015, hill = 0.0025;
  static constexpr double goal_reward = 100.0, effort_cost = 0.1;
};

struct MountainCarState {
  double x = -0.5, v = 0.0;
  bool operator==(const MountainCarState&) const = default;
};

/// One step with force `u` (clipped to [-1, 1]); `goal` says whether it reached the flag.
MountainCarState mountain_car_step(const MountainCarState& s, double u, bool* goal) noexcept;

class MountainCarTask final : public Task {
 public:
  static constexpr int kStateSize = 2;
  std::string_view name() const noexcept override { return "mountaincar"; }
  int state_size() const noexcept override { return kStateSize; }
  int action_size() const noexcept override { return 1; }
  double control_period() const noexcept override { return 0.05; }  // not part of the task: the sim's pace
  void reset(std::uint64_t seed) override;
  std::span<const double> state() const noexcept override { return observation_; }
  StepResult step(std::span<const double> action) override;

  void begin_episode();
  const MountainCarState& physical() const noexcept { return car_; }
  void set_physical(const MountainCarState& s) noexcept;

 private:
  MountainCarState car_;
  std::array<double, kStateSize> observation_{};
  Rng rng_{1};
};

/// A hand-coded car: full force in the direction it moves (to the left from rest).
class MountainCarBaseline final : public Controller {
 public:
  void act(std::span<const double> state, std::span<double> action) override;
};

/// The episode protocol (episodes.hpp): 50 training episodes of at most 999
/// steps (an episode ends at the flag), then 10 greedy episodes; the score
/// is their mean return, and the run reports in which training episode the
/// car first reached the flag and in how many greedy episodes it does.
struct MountainCarProtocol : EpisodeProtocol {
  MountainCarProtocol() {
    train_steps = 50 * 999;
    episode_steps = 999;
    end_at_terminal = true;
  }
};
RunResult run_mountain_car_protocol(Controller& controller, const MountainCarProtocol& protocol, std::uint64_t seed,
                                    const Progress& progress = {}, const Trace& trace = {});

}  // namespace wirefit::sim
