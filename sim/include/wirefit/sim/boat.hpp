#pragma once
/// @file
/// The boat navigation task (§3.4): a boat with left and right thrusters
/// steers to a target. Dynamics Eq 3.7 in body-fixed coordinates, Euler
/// integration with time step 1; reward Eq 3.8 (distance, energy and change
/// penalties); evaluation protocol of §4.2.

#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

#include "wirefit/common/random.hpp"
#include "wirefit/common/replay_transform.hpp"
#include "wirefit/sim/plant.hpp"

namespace wirefit::sim {

/// Full physical state of the boat, world frame for pose, body frame for velocities.
struct BoatState {
  double x = 0.0, y = 0.0, heading = 0.0;        // world position and rotation theta
  double surge = 0.0, sway = 0.0, yaw_rate = 0.0;  // body-frame velocities x', y', theta'
  double last_a = 0.0, last_b = 0.0;             // previous thrusts a, b (Eq 3.8)
  double target_x = 1.0, target_y = 0.0;         // world target
};

/// How "Position and rotation are integrated using the Euler method with a
/// time step of 1" (§3.4) is read. Each is one Euler step of Eq 3.7; see
/// `boat_step`. RESULTS.md measures all three.
enum class BoatIntegration : std::uint8_t {
  /// Pose advances with the old velocities, then the velocities update: an
  /// action reaches the position one step later.
  explicit_euler,
  /// The velocities update first, then heading and position advance with
  /// the new ones (semi-implicit, or symplectic, Euler). The default.
  semi_implicit,
  /// As semi_implicit, but the hull's momentum is kept in the world frame
  /// while it turns (friction and thrust act in the body frame), so a turn
  /// turns velocity into sway: "easy to over-steer" (§3.4).
  world_momentum,
};
/// "explicit", "semi-implicit" or "world-momentum".
const char* boat_integration_name(BoatIntegration integration) noexcept;
/// Parse a name of `boat_integration_name`; false (and `out` unchanged) otherwise.
bool parse_boat_integration(std::string_view text, BoatIntegration& out) noexcept;

/// One Euler step (time step 1) of Eq 3.7 with thrusts A (left) and B
/// (right) in [-1, 1], body-fixed accelerations
///   theta'' = 0.1 (A - B) - 0.15 theta',  x'' = 0.1 (A + B) - 0.15 x',  y'' = -0.15 y',
/// integrated as `integration` says:
/// - explicit: pose += old velocities (rotated by the old heading), then velocities += accelerations;
/// - semi-implicit: velocities += accelerations, heading += new yaw rate, then
///   position += new body velocities rotated by the new heading;
/// - world-momentum: velocities += accelerations, position += new velocities
///   rotated by the old heading (the world-frame velocity), heading += new
///   yaw rate, and the body-frame velocities are that same world velocity
///   seen from the new heading.
BoatState boat_step(const BoatState& s, double a, double b,
                    BoatIntegration integration = BoatIntegration::semi_implicit) noexcept;
/// The angle the body frame turns through in that step (the heading change),
/// from the body-frame yaw rate before it and the thrusts.
double boat_turn(double yaw_rate, double a, double b, BoatIntegration integration) noexcept;

/// Eq 3.8: r = -0.5 |target| - 0.5 (A^2 + B^2) - 2 ((A - a)^2 + (B - b)^2).
double boat_reward(double distance, double a, double b, double last_a, double last_b) noexcept;

/// The task moves its target itself every `steps_per_target` steps (§4.2:
/// one unit away in a random direction), inside the step, so the step that
/// moves it reports an irrelevant transition (§5.1).
class BoatTask final : public Task {
 public:
  explicit BoatTask(int steps_per_target = 200,
                    BoatIntegration integration = BoatIntegration::semi_implicit)
      : steps_per_target_(steps_per_target), integration_(integration) {}

  /// State (Fig 3.10 plus the previous thrusts): target x', y' in the body
  /// frame, surge and sway velocity, yaw rate, previous thrusts a, b.
  static constexpr int kStateSize = 7;

  std::string_view name() const noexcept override { return "boat"; }
  int state_size() const noexcept override { return kStateSize; }
  int action_size() const noexcept override { return 2; }
  double control_period() const noexcept override { return 0.1; }
  void reset(std::uint64_t seed) override;
  std::span<const double> state() const noexcept override { return observation_; }
  StepResult step(std::span<const double> action) override;

  double distance_to_target() const noexcept;
  /// Distance to the target at the end of the last step, before any target move.
  double last_distance() const noexcept { return last_distance_; }
  /// Index of the target the last step was scored against (0 = first).
  int last_target() const noexcept { return last_target_; }
  const BoatState& physical() const noexcept { return boat_; }

 private:
  void new_target();
  void observe() noexcept;
  int steps_per_target_;
  BoatIntegration integration_;
  BoatState boat_;
  std::array<double, kStateSize> observation_{};
  Rng rng_{1};
  int target_ = 0;
  int steps_in_target_ = 0;
  int last_target_ = 0;
  double last_distance_ = 1.0;
};

/// The hand-coded baseline: turn toward the target with yaw-rate damping,
/// drive forward in proportion to the along-heading distance with surge damping.
/// `gain` scales every gain and `limit` bounds the forward and the turning
/// command (each thruster gets forward ± turn); smaller values make a gentler
/// controller, for comparing what Eq 3.8 pays for gentleness.
class BoatBaseline final : public Controller {
 public:
  /// Throws std::invalid_argument unless gain > 0 and 0 < limit <= 1.
  explicit BoatBaseline(double gain = 1.0, double limit = 0.5);
  void act(std::span<const double> state, std::span<double> action) override;

 private:
  double gain_, limit_;
};

/// Move the target of a boat experience by (dx, dy) in the body frame of its
/// first state, and recompute the reward (Eq 3.8) for the moved target. The
/// body frame turns over the step by `boat_turn` (the recorded yaw rate,
/// state[4], and the thrusts), so the offset is rotated into the next
/// state's frame. The result is the experience the boat would have had with
/// its target there.
void boat_move_target(MutableExperience& experience, double dx, double dy,
                      BoatIntegration integration = BoatIntegration::semi_implicit) noexcept;

/// Learning from phantom targets (§3.4.2): with probability `probability` a
/// replayed experience has its target moved by a random distance (uniform in
/// [0, radius], in a uniform direction). Probability 1 learns purely from
/// phantom targets: the real target is never used.
class BoatPhantomTargets final : public ReplayTransform {
 public:
  explicit BoatPhantomTargets(double probability, double radius = 1.0,
                              BoatIntegration integration = BoatIntegration::semi_implicit)
      : probability_(probability), radius_(radius), integration_(integration) {}
  void apply(MutableExperience& experience, Rng& rng) const noexcept override;

 private:
  double probability_, radius_;
  BoatIntegration integration_;
};

/// Mirror a boat experience in its own heading axis: the sideways components
/// (target y', sway, yaw rate) change sign and the left and right thrusts
/// swap, in the previous thrusts and in any pending commands appended by
/// DelayedPlant. The reward (Eq 3.8) is unchanged.
void boat_mirror(MutableExperience& experience) noexcept;

}  // namespace wirefit::sim
