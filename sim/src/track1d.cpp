#include "wirefit/sim/track1d.hpp"

#include <algorithm>
#include <cmath>

namespace wirefit::sim {

double track_step(double position, double u, double dt) noexcept {
  return position + dt * 0.2 * u;  // Appendix A: dp/dt = 0.2 u
}

double track_reward(double error, double velocity) noexcept {
  return -0.9 * std::abs(error) - 0.1 * std::abs(velocity);  // Fig A.1 gains
}

void TrackTask::reset(std::uint64_t seed) {
  rng_.reseed(seed);
  position_ = 0.0;
  velocity_ = 0.0;
  new_target();
  last_error_ = std::abs(target_ - position_);
  last_target_ = target_;
}

void TrackTask::new_target() {
  target_ = rng_.uniform(-1.0, 1.0);
  hold_ = min_hold_ + static_cast<int>(rng_.below(static_cast<std::uint64_t>(max_hold_ - min_hold_ + 1)));
  observe();
}

void TrackTask::observe() noexcept { observation_ = {target_ - position_, velocity_}; }

StepResult TrackTask::step(std::span<const double> action) {
  const double u = std::clamp(action[0], -1.0, 1.0);
  position_ = track_step(position_, u, kPeriod);
  velocity_ = 0.2 * u;
  observe();
  last_error_ = std::abs(target_ - position_);
  last_target_ = target_;
  StepResult r;
  r.reward = track_reward(target_ - position_, velocity_);
  if (--hold_ == 0) {
    new_target();
    r.irrelevant = true;  // Appendix A: learning is disabled while the target changes
  }
  return r;
}

bool TrackTask::veto(std::span<const double> proposed, std::span<double> actual) {
  if (limit_ <= 0.0) return false;
  const double next = track_step(position_, std::clamp(proposed[0], -1.0, 1.0), kPeriod);
  if (std::abs(next) <= limit_ || std::abs(next) <= std::abs(position_)) return false;
  actual[0] = 0.0;  // §5.4, as on the Nomad: the safety system holds still instead
  return true;
}

double TrackTask::vetoed_reward(std::span<const double> proposed, const StepResult& executed) const {
  (void)executed;
  // Eq 5.4: the error the step actually left, with the velocity the proposed action asked for.
  return track_reward(target_ - position_, 0.2 * std::clamp(proposed[0], -1.0, 1.0));
}

void track_mirror(MutableExperience& e) noexcept { negate_experience(e); }

void TrackBaseline::act(std::span<const double> state, std::span<double> action) {
  action[0] = std::clamp(state[0] / (0.2 * TrackTask::kPeriod), -1.0, 1.0);
}

RunResult run_track_protocol(Controller& controller, const TrackProtocol& protocol,
                             std::uint64_t seed, const Progress& progress,
                             const Trace& trace) {
  TrackTask plant(protocol.min_hold, protocol.max_hold, protocol.limit);
  DelayedPlant task(plant, protocol.delays);
  task.reset(seed);
  ControlLoop loop(task, controller, protocol.realtime);
  RunResult run;
  const int blocks = (protocol.steps + protocol.block - 1) / protocol.block;
  run.series.assign(static_cast<std::size_t>(blocks), 0.0);
  for (int step = 0; step < protocol.steps; ++step) {
    loop.step();
    if (trace) {
      // The target the step was scored against (before any jump) and the position after it.
      const std::array<double, 4> row{static_cast<double>(step + 1), plant.last_target(),
                                      plant.position(), plant.velocity()};
      trace(row);
    }
    const auto b = static_cast<std::size_t>(step / protocol.block);
    run.series[b] += plant.last_error();
    if ((step + 1) % protocol.block == 0 && progress) progress(static_cast<int>(b) + 1, blocks);
  }
  if (protocol.steps % protocol.block != 0 && progress) progress(blocks, blocks);
  for (std::size_t b = 0; b < run.series.size(); ++b) {
    const int first = static_cast<int>(b) * protocol.block;
    run.series[b] /= std::min(protocol.block, protocol.steps - first);  // the last block may be short
  }
  account(loop.counts(), run);
  const auto n = run.series.size(), scored = static_cast<std::size_t>(protocol.scored_blocks);
  run.score = mean_of(run.series, n > scored ? n - scored : 0, n);
  return run;
}

}  // namespace wirefit::sim
