#include "wirefit/sim/reacher.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace wirefit::sim {

using R = ReacherConstants;

std::array<double, 2> reacher_tip(const ReacherState& s) noexcept {
  return {R::length * (std::cos(s.q1) + std::cos(s.q1 + s.q2)), R::length * (std::sin(s.q1) + std::sin(s.q1 + s.q2))};
}

ReacherState reacher_step(const ReacherState& s, const std::array<double, 2>& torque) noexcept {
  const double t1 = std::clamp(torque[0], -R::max_torque, R::max_torque);
  const double t2 = std::clamp(torque[1], -R::max_torque, R::max_torque);
  const double dt = R::time_step / R::substeps;
  constexpr double ml2 = R::mass * R::length * R::length;
  ReacherState n = s;
  for (int i = 0; i < R::substeps; ++i) {
    const double c2 = std::cos(n.q2), s2 = std::sin(n.q2);
    // M(q) q'' = tau - c(q, q') - b q' for point masses at the links' ends.
    const double m11 = ml2 * (3.0 + 2.0 * c2), m12 = ml2 * (1.0 + c2), m22 = ml2;
    const double f1 = t1 + ml2 * s2 * (2.0 * n.w1 * n.w2 + n.w2 * n.w2) - R::friction * n.w1;
    const double f2 = t2 - ml2 * s2 * n.w1 * n.w1 - R::friction * n.w2;
    const double det = m11 * m22 - m12 * m12;  // = ml2^2 (2 - cos^2 q2) > 0
    const double a1 = (m22 * f1 - m12 * f2) / det, a2 = (m11 * f2 - m12 * f1) / det;
    // Semi-implicit Euler: the rates first, then the angles from the new rates.
    n.w1 = std::clamp(n.w1 + a1 * dt, -R::max_speed, R::max_speed);
    n.w2 = std::clamp(n.w2 + a2 * dt, -R::max_speed, R::max_speed);
    n.q1 += n.w1 * dt;
    n.q2 += n.w2 * dt;
  }
  return n;
}

void ReacherTask::reset(std::uint64_t seed) {
  rng_ = Rng(seed);
  begin_episode();
}

void ReacherTask::begin_episode() {
  arm_ = ReacherState{rng_.uniform(-std::numbers::pi, std::numbers::pi),
                      rng_.uniform(-std::numbers::pi, std::numbers::pi), 0.0, 0.0};
  const double angle = rng_.uniform(-std::numbers::pi, std::numbers::pi);
  const double radius = rng_.uniform(R::min_reach, R::max_reach);
  target_ = {radius * std::cos(angle), radius * std::sin(angle)};
  observe();
}

void ReacherTask::set_physical(const ReacherState& s, const std::array<double, 2>& target) noexcept {
  arm_ = s;
  target_ = target;
  observe();
}

double ReacherTask::distance() const noexcept {
  const auto tip = reacher_tip(arm_);
  return std::hypot(target_[0] - tip[0], target_[1] - tip[1]);
}

void ReacherTask::observe() noexcept {
  const auto tip = reacher_tip(arm_);
  observation_ = {std::cos(arm_.q1), std::sin(arm_.q1), std::cos(arm_.q2), std::sin(arm_.q2),
                  arm_.w1,           arm_.w2,           target_[0] - tip[0], target_[1] - tip[1]};
}

StepResult ReacherTask::step(std::span<const double> action) {
  const double u1 = std::clamp(action[0], -1.0, 1.0), u2 = std::clamp(action[1], -1.0, 1.0);
  arm_ = reacher_step(arm_, {R::max_torque * u1, R::max_torque * u2});
  observe();
  StepResult r;
  r.reward = -distance() - R::effort_cost * (u1 * u1 + u2 * u2);
  return r;
}

void ReacherBaseline::act(std::span<const double> state, std::span<double> action) {
  const double q1 = std::atan2(state[1], state[0]), q2 = std::atan2(state[3], state[2]);
  const double w1 = state[4], w2 = state[5], ex = state[6], ey = state[7];
  // Jacobian of the tip: J = [[-s1 - s12, -s12], [c1 + c12, c12]] (unit links).
  const double s1 = std::sin(q1), c1 = std::cos(q1), s12 = std::sin(q1 + q2), c12 = std::cos(q1 + q2);
  const double j11 = -s1 - s12, j12 = -s12, j21 = c1 + c12, j22 = c12;
  const double vx = j11 * w1 + j12 * w2, vy = j21 * w1 + j22 * w2;
  const double fx = 12.0 * ex - 6.0 * vx, fy = 12.0 * ey - 6.0 * vy;
  const double t1 = j11 * fx + j21 * fy - 0.5 * w1, t2 = j12 * fx + j22 * fy - 0.5 * w2;
  action[0] = std::clamp(t1 / R::max_torque, -1.0, 1.0);
  action[1] = std::clamp(t2 / R::max_torque, -1.0, 1.0);
}

RunResult run_reacher_protocol(Controller& controller, const ReacherProtocol& protocol, std::uint64_t seed,
                               const Progress& progress, const Trace& trace) {
  ReacherTask plant;
  return run_episodes(
      plant, [&plant] { plant.begin_episode(); }, controller, protocol, seed, progress, trace,
      [&plant](int episode, const Trace& write) {
        const ReacherState& s = plant.physical();
        const std::array<double, 6> row{static_cast<double>(episode), s.q1, s.q2, plant.target()[0],
                                        plant.target()[1], plant.distance()};
        write(row);
      });
}

}  // namespace wirefit::sim
