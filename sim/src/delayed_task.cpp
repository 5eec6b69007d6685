#include "wirefit/sim/delayed_task.hpp"

#include <algorithm>
#include <stdexcept>

namespace wirefit::sim {

std::string Delays::validate() const {
  if (sensing < 0 || sensing > kMax) {
    return "sensing delay " + std::to_string(sensing) + " is outside [0, " + std::to_string(kMax) + "] steps";
  }
  if (actuation < 0 || actuation > kMax) {
    return "actuation delay " + std::to_string(actuation) + " is outside [0, " + std::to_string(kMax) +
           "] steps";
  }
  return {};
}

namespace {

const Delays& checked(const Delays& d) {
  if (const std::string problem = d.validate(); !problem.empty()) throw std::invalid_argument(problem);
  return d;
}

}  // namespace

DelayedTask::DelayedTask(Task& plant, Delays delays)
    : plant_(plant),
      delays_(checked(delays)),
      in_flight_(static_cast<std::size_t>(delays.sensing) + 1),
      commands_(static_cast<std::size_t>(delays.actuation * plant.action_size()), 0.0),
      applied_(static_cast<std::size_t>(plant.action_size()), 0.0),
      history_(static_cast<std::size_t>(delays.extra_state(plant.action_size())), 0.0),
      state_(static_cast<std::size_t>(plant.state_size() + delays.extra_state(plant.action_size())),
             0.0) {
  const auto n = static_cast<std::size_t>(plant.state_size());
  for (Sensed& s : in_flight_) s.state.assign(n, 0.0);
  current_.state.assign(n, 0.0);
  restart();
}

void DelayedTask::reset(std::uint64_t seed) {
  plant_.reset(seed);
  restart();
}

void DelayedTask::sense_into(Sensed& s, const StepResult& result) const {
  const auto observed = plant_.state();
  std::copy(observed.begin(), observed.end(), s.state.begin());
  s.valid = plant_.state_valid();
  s.result = result;
}

void DelayedTask::compose_state() noexcept {
  std::copy(current_.state.begin(), current_.state.end(), state_.begin());
  // The ring from its oldest entry on.
  const auto split = static_cast<std::ptrdiff_t>(history_head_ * applied_.size());
  auto out = state_.begin() + static_cast<std::ptrdiff_t>(current_.state.size());
  out = std::copy(history_.begin() + split, history_.end(), out);
  std::copy(history_.begin(), history_.begin() + split, out);
}

void DelayedTask::restart() {
  finished_ = false;
  plant_stepped_ = false;
  std::fill(commands_.begin(), commands_.end(), 0.0);  // rest while the actuation pipeline fills
  command_head_ = 0;
  std::fill(history_.begin(), history_.end(), 0.0);
  history_head_ = 0;
  sense_into(current_, StepResult{});
  in_head_ = 0;
  in_count_ = 0;
  if (delays_.sensing == 0) {
    compose_state();
    return;
  }
  // Nothing has been sensed yet: the robot sees the starting observation,
  // invalid, until the real one arrives `sensing` steps from now.
  current_.valid = false;
  for (int i = 0; i < delays_.sensing; ++i) {
    Sensed& s = in_flight_[in_count_++];
    sense_into(s, StepResult{});
    s.valid = s.valid && i == delays_.sensing - 1;  // only the last one is a real reading
  }
  compose_state();
}

std::span<const double> DelayedTask::state() const noexcept { return state_; }

bool DelayedTask::state_valid() const noexcept { return current_.valid; }

StepResult DelayedTask::step(std::span<const double> action) {
  // Actuation: the plant gets the command given `actuation` steps ago.
  std::span<const double> applied = action;
  if (delays_.actuation > 0) {
    const auto a = static_cast<std::size_t>(plant_.action_size());
    double* slot = commands_.data() + command_head_ * a;
    std::copy_n(slot, a, applied_.begin());
    std::copy_n(action.begin(), a, slot);
    command_head_ = (command_head_ + 1) % static_cast<std::size_t>(delays_.actuation);
    applied = applied_;
  }
  if (!history_.empty()) {
    const std::size_t a = applied_.size(), slots = history_.size() / a;
    std::copy_n(action.begin(), a, history_.begin() + static_cast<std::ptrdiff_t>(history_head_ * a));
    history_head_ = (history_head_ + 1) % slots;
  }
  plant_stepped_ = !finished_;
  if (plant_stepped_) {
    const StepResult result = plant_.step(applied);
    finished_ = result.terminal;
    sense_into(in_flight_[(in_head_ + in_count_) % in_flight_.size()], result);
    ++in_count_;
  }
  // Sensing: deliver the oldest reading in flight.
  if (in_count_ > 0) {
    std::swap(current_, in_flight_[in_head_]);
    in_head_ = (in_head_ + 1) % in_flight_.size();
    --in_count_;
  } else {
    current_.result = StepResult{0.0, true, false};  // the end was delivered already
  }
  compose_state();
  return current_.result;
}

}  // namespace wirefit::sim
