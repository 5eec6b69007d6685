#include "wirefit/sim/delayed_plant.hpp"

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
  for (const SensorDelay& f : faster) {
    if (f.delay < 0 || f.delay >= sensing) {
      return "a faster sensor's delay " + std::to_string(f.delay) + " is outside [0, " +
             std::to_string(sensing) + ") steps (the sensing delay)";
    }
    if (f.behaviour < 0 || f.first < 0 || f.count < 1) {
      return "a faster sensor needs a behaviour >= 0, a first component >= 0 and a count >= 1";
    }
  }
  return {};
}

namespace {

const Delays& checked(const Delays& d, const Plant& plant) {
  if (const std::string problem = d.validate(); !problem.empty()) throw std::invalid_argument(problem);
  for (const SensorDelay& f : d.faster) {
    if (f.behaviour >= plant.behaviour_count() ||
        f.first + f.count > plant.state_size(f.behaviour)) {
      throw std::invalid_argument("a faster sensor's components " + std::to_string(f.first) + ".." +
                                  std::to_string(f.first + f.count - 1) + " of behaviour " +
                                  std::to_string(f.behaviour) + " are not in " + std::string(plant.name()) +
                                  "'s observation");
    }
  }
  return d;
}

}  // namespace

DelayedPlant::DelayedPlant(Plant& plant, const Delays& delays)
    : plant_(plant),
      delays_(checked(delays, plant)),
      behaviours_(static_cast<std::size_t>(plant.behaviour_count())),
      in_flight_(static_cast<std::size_t>(delays.sensing) + 1),
      stepped_(behaviours_),
      commands_(static_cast<std::size_t>(std::max(delays.actuation * plant.action_size(),
                                                  delays.extra_state(plant.action_size()))),
                0.0),
      applied_(static_cast<std::size_t>(plant.action_size()), 0.0) {
  auto shape = [this](Sensed& s) {
    s.states.resize(behaviours_);
    for (std::size_t b = 0; b < behaviours_; ++b) {
      s.states[b].assign(static_cast<std::size_t>(plant_.state_size(static_cast<int>(b))), 0.0);
    }
    s.valid.assign(behaviours_, 0);
    s.results.assign(behaviours_, StepResult{});
  };
  for (Sensed& s : in_flight_) shape(s);
  shape(current_);
  for (std::size_t b = 0; b < behaviours_; ++b) {
    states_.emplace_back(static_cast<std::size_t>(state_size(static_cast<int>(b))), 0.0);
  }
  restart();
}

void DelayedPlant::reset(std::uint64_t seed) {
  plant_.reset(seed);
  restart();
}

void DelayedPlant::sense_into(Sensed& s) const {
  for (std::size_t b = 0; b < behaviours_; ++b) {
    const auto observed = plant_.state(static_cast<int>(b));
    std::copy(observed.begin(), observed.end(), s.states[b].begin());
    s.valid[b] = plant_.state_valid(static_cast<int>(b)) ? 1 : 0;
  }
}

const DelayedPlant::Sensed& DelayedPlant::reading(int age) const noexcept {
  // in_flight_ holds the in_count_ readings newer than current_, the newest
  // last. The newest is `idle_steps_` old: a plant that has ended stays as
  // it was, so every later reading would equal it.
  const auto a = static_cast<std::size_t>(std::max(0, age - idle_steps_));
  if (a >= in_count_) return current_;
  return in_flight_[(in_head_ + in_count_ - 1 - a) % in_flight_.size()];
}

void DelayedPlant::compose_states() noexcept {
  // Each behaviour's observation, then (when they are in the state) the
  // pending commands: the whole command ring from its oldest entry on.
  const bool pending = delays_.extra_state(plant_.action_size()) > 0;
  const auto split = static_cast<std::ptrdiff_t>(command_head_ * applied_.size());
  for (std::size_t b = 0; b < behaviours_; ++b) {
    const auto& observed = current_.states[b];
    auto out = std::copy(observed.begin(), observed.end(), states_[b].begin());
    for (const SensorDelay& f : delays_.faster) {
      if (static_cast<std::size_t>(f.behaviour) != b) continue;
      const auto& fresh = reading(f.delay).states[b];
      std::copy_n(fresh.begin() + f.first, f.count, states_[b].begin() + f.first);
    }
    if (!pending) continue;
    out = std::copy(commands_.begin() + split, commands_.end(), out);
    std::copy(commands_.begin(), commands_.begin() + split, out);
  }
}

void DelayedPlant::restart() {
  finished_ = false;
  plant_stepped_ = false;
  idle_steps_ = 0;
  std::fill(commands_.begin(), commands_.end(), 0.0);  // rest while the actuation pipeline fills
  command_head_ = 0;
  sense_into(current_);
  std::fill(current_.results.begin(), current_.results.end(), StepResult{});
  in_head_ = 0;
  in_count_ = 0;
  if (delays_.sensing > 0) {
    // Nothing has been sensed yet: the robot sees the starting observations,
    // invalid, until the real ones arrive `sensing` steps from now.
    std::fill(current_.valid.begin(), current_.valid.end(), 0);
    for (int i = 0; i < delays_.sensing; ++i) {
      Sensed& s = in_flight_[in_count_++];
      sense_into(s);
      std::fill(s.results.begin(), s.results.end(), StepResult{});
      if (i + 1 < delays_.sensing) std::fill(s.valid.begin(), s.valid.end(), 0);  // only the last is real
    }
  }
  compose_states();
}

std::span<const double> DelayedPlant::state(int b) const noexcept {
  return states_[static_cast<std::size_t>(b)];
}

bool DelayedPlant::state_valid(int b) const noexcept {
  return current_.valid[static_cast<std::size_t>(b)] != 0;
}

void DelayedPlant::step(std::span<const double> action, std::span<StepResult> results) {
  // Actuation: the plant gets the command given `actuation` steps ago, the
  // actuation-th most recent in the ring; then this one replaces the oldest.
  std::span<const double> applied = action;
  const std::size_t a = applied_.size();
  if (!commands_.empty()) {
    const std::size_t slots = commands_.size() / a, m = static_cast<std::size_t>(delays_.actuation);
    if (m > 0) {
      std::copy_n(commands_.begin() + static_cast<std::ptrdiff_t>(((command_head_ + slots - m) % slots) * a), a,
                  applied_.begin());
      applied = applied_;
    }
    std::copy_n(action.begin(), a, commands_.begin() + static_cast<std::ptrdiff_t>(command_head_ * a));
    command_head_ = (command_head_ + 1) % slots;
  }
  plant_stepped_ = !finished_;
  idle_steps_ = plant_stepped_ ? 0 : idle_steps_ + 1;
  if (plant_stepped_) {
    plant_.step(applied, stepped_);
    finished_ = std::all_of(stepped_.begin(), stepped_.end(), [](const StepResult& r) { return r.terminal; });
    Sensed& s = in_flight_[(in_head_ + in_count_) % in_flight_.size()];
    sense_into(s);
    std::copy(stepped_.begin(), stepped_.end(), s.results.begin());
    ++in_count_;
  }
  // Sensing: deliver the oldest reading in flight.
  if (in_count_ > 0) {
    std::swap(current_, in_flight_[in_head_]);
    in_head_ = (in_head_ + 1) % in_flight_.size();
    --in_count_;
  } else {  // the end was delivered already
    std::fill(current_.results.begin(), current_.results.end(), StepResult{0.0, true, false});
  }
  compose_states();
  std::copy(current_.results.begin(), current_.results.end(), results.begin());
}

}  // namespace wirefit::sim
