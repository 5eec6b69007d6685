#pragma once
/// @file
/// A two-link planar arm reaching for random targets (beyond the thesis; a
/// plant with two-dimensional actions). Two links of 1 m with 1 kg at each
/// link's end, in a horizontal plane (no gravity), a viscous friction of
/// 0.5 N m s per joint and a motor of at most 2 N m per joint. The joint
/// accelerations are the two-link manipulator's,
///   M(q) q'' + c(q, q') + b q' = tau,
///   M = [[3 + 2 cos q2, 1 + cos q2], [1 + cos q2, 1]],
///   c = [-sin q2 (2 q1' q2' + q2'^2), sin q2 q1'^2],
/// integrated semi-implicitly (rates, then angles) in 5 substeps of 0.01 s
/// per control period of 0.05 s, the rates clipped to +-8 rad/s. A target
/// is drawn uniformly in angle and in radius over [0.3, 1.9] m; the reward
/// per step is -(distance from the arm's tip to the target in m) - 0.05 |u|^2
/// with u the action in [-1, 1]^2. Episodes of 100 steps (5 s) end by time.
/// The learner sees (cos q1, sin q1, cos q2, sin q2, q1', q2', dx, dy) with
/// (dx, dy) the target less the tip, in raw units.

#include <array>
#include <cstdint>

#include "wirefit/common/random.hpp"
#include "wirefit/sim/episodes.hpp"
#include "wirefit/sim/protocol.hpp"

namespace wirefit::sim {

struct ReacherConstants {
  static constexpr double length = 1.0, mass = 1.0;  ///< each link, the mass at its end
  static constexpr double friction = 0.5;            ///< N m s per joint
  static constexpr double max_torque = 2.0;          ///< N m per joint: the action in [-1, 1] scales to it
  static constexpr double time_step = 0.05;          ///< s per control period
  static constexpr int substeps = 5;
  static constexpr double max_speed = 8.0;           ///< rad/s
  static constexpr double min_reach = 0.3, max_reach = 1.9;  ///< m: where targets are drawn
  static constexpr double effort_cost = 0.05;
};

struct ReacherState {
  double q1 = 0.0, q2 = 0.0;    ///< joint angles, rad (q2 relative to the first link)
  double w1 = 0.0, w2 = 0.0;    ///< joint rates, rad/s
};

/// The tip of the arm at these angles, m.
std::array<double, 2> reacher_tip(const ReacherState& s) noexcept;
/// One control period with torques `torque` (N m, clipped to the motors').
ReacherState reacher_step(const ReacherState& s, const std::array<double, 2>& torque) noexcept;

class ReacherTask final : public Task {
 public:
  static constexpr int kStateSize = 8;
  std::string_view name() const noexcept override { return "reacher"; }
  int state_size() const noexcept override { return kStateSize; }
  int action_size() const noexcept override { return 2; }
  double control_period() const noexcept override { return ReacherConstants::time_step; }
  /// Seeds the draws and begins an episode.
  void reset(std::uint64_t seed) override;
  std::span<const double> state() const noexcept override { return observation_; }
  StepResult step(std::span<const double> action) override;

  /// A new episode: the angles uniform in [-pi, pi], at rest, a new target.
  void begin_episode();
  const ReacherState& physical() const noexcept { return arm_; }
  const std::array<double, 2>& target() const noexcept { return target_; }
  void set_physical(const ReacherState& s, const std::array<double, 2>& target) noexcept;
  double distance() const noexcept;

 private:
  void observe() noexcept;
  ReacherState arm_;
  std::array<double, 2> target_{1.0, 0.0};
  std::array<double, kStateSize> observation_{};
  Rng rng_{1};
};

/// A hand-coded reach: the tip pulled toward the target by a spring and a
/// damper in the plane, through the Jacobian's transpose,
/// tau = J^T (12 e - 6 v) - 0.5 q', clipped to the motors (e the target less
/// the tip, v the tip's velocity).
class ReacherBaseline final : public Controller {
 public:
  void act(std::span<const double> state, std::span<double> action) override;
};

/// The episode protocol (episodes.hpp): 30,000 training steps in episodes of
/// 100, then 10 greedy episodes; the score is their mean return.
struct ReacherProtocol : EpisodeProtocol {
  ReacherProtocol() {
    train_steps = 30000;
    episode_steps = 100;
  }
};
RunResult run_reacher_protocol(Controller& controller, const ReacherProtocol& protocol, std::uint64_t seed,
                               const Progress& progress = {}, const Trace& trace = {});

}  // namespace wirefit::sim
