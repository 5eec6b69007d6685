#include "wirefit/sim/mountain_car.hpp"

#include <algorithm>
#include <cmath>

namespace wirefit::sim {

using M = MountainCarConstants;

MountainCarState mountain_car_step(const MountainCarState& s, double u, bool* goal) noexcept {
  const double force = std::clamp(u, -1.0, 1.0);
  MountainCarState n;
  n.v = std::clamp(s.v + force * M::power - M::hill * std::cos(3.0 * s.x), -M::max_speed, M::max_speed);
  n.x = std::clamp(s.x + n.v, M::min_position, M::max_position);
  if (n.x == M::min_position && n.v < 0.0) n.v = 0.0;
  if (goal != nullptr) *goal = n.x >= M::goal_position && n.v >= 0.0;
  return n;
}

void MountainCarTask::reset(std::uint64_t seed) {
  rng_ = Rng(seed);
  begin_episode();
}

void MountainCarTask::begin_episode() { set_physical({rng_.uniform(-0.6, -0.4), 0.0}); }

void MountainCarTask::set_physical(const MountainCarState& s) noexcept {
  car_ = s;
  observation_ = {car_.x, car_.v};
}

StepResult MountainCarTask::step(std::span<const double> action) {
  const double u = std::clamp(action[0], -1.0, 1.0);
  bool goal = false;
  set_physical(mountain_car_step(car_, u, &goal));
  StepResult r;
  r.reward = -M::effort_cost * u * u + (goal ? M::goal_reward : 0.0);
  r.terminal = goal;
  return r;
}

void MountainCarBaseline::act(std::span<const double> state, std::span<double> action) {
  action[0] = state[1] > 0.0 ? 1.0 : -1.0;
}

RunResult run_mountain_car_protocol(Controller& controller, const MountainCarProtocol& protocol, std::uint64_t seed,
                                    const Progress& progress, const Trace& trace) {
  MountainCarTask plant;
  return run_episodes(
      plant, [&plant] { plant.begin_episode(); }, controller, protocol, seed, progress, trace,
      [&plant](int episode, const Trace& write) {
        const std::array<double, 3> row{static_cast<double>(episode), plant.physical().x, plant.physical().v};
        write(row);
      });
}

}  // namespace wirefit::sim
