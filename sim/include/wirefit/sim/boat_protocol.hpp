#pragma once
/// @file
/// The boat's evaluation protocol (§4.2): targets one unit away in a random
/// direction, 200 steps each, 40 targets; a target's score is the mean
/// distance to it over its 200 steps; a run's score is the mean over
/// targets 36 to 40. Random firing scores about 1, the thesis's hand-coded
/// controller about 0.25.

#include <functional>
#include <vector>

#include "wirefit/sim/boat.hpp"
#include "wirefit/sim/protocol.hpp"

namespace wirefit::sim {

struct BoatProtocol {
  int targets = 40;
  int steps_per_target = 200;
  int score_from = 36;  ///< first scored target, 1-based
  int score_to = 40;    ///< last scored target, 1-based
  BoatIntegration integration = BoatIntegration::semi_implicit;  ///< how Eq 3.7 is integrated
  bool realtime = false;  ///< step at the task's control period instead of as fast as possible
  Delays delays;          ///< sensing and actuation delays; scores use the true distance
};

/// Called after every step with the boat's state (for trajectories).
using BoatTrace = std::function<void(int target, const BoatState&)>;

/// RunResult::series holds the mean distance per target; the score is the
/// mean over the scored targets. Metrics: `scored_reward`, the mean Eq 3.8
/// reward per step over the scored targets (what a learner maximises), and
/// `scored_thrust_energy`, the mean A^2 + B^2 over the same steps.
RunResult run_boat_protocol(Controller& controller, const BoatProtocol& protocol,
                          std::uint64_t seed, const Progress& progress = {},
                          const BoatTrace& trace = {});

}  // namespace wirefit::sim
