#include "wirefit/sim/control_loop.hpp"

#include <stdexcept>
#include <string>
#include <thread>

namespace wirefit::sim {

ControlLoop::ControlLoop(Plant& plant, std::vector<Controller*> controllers, Arbiter arbiter,
                         bool realtime, Sharing sharing)
    : plant_(plant),
      controllers_(std::move(controllers)),
      arbiter_(std::move(arbiter)),
      realtime_(realtime),
      sharing_(sharing),
      period_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(plant.control_period()))),
      start_(std::chrono::steady_clock::now()) {
  const int n = plant_.behaviour_count();
  if (n < 1) throw std::invalid_argument("a plant needs at least one behaviour");
  if (static_cast<int>(controllers_.size()) != n) {
    throw std::invalid_argument("the plant has " + std::to_string(n) + " behaviours but " +
                                std::to_string(controllers_.size()) + " controllers were given");
  }
  for (int b = 0; b < n; ++b) {
    if (controllers_[static_cast<std::size_t>(b)] == nullptr) {
      throw std::invalid_argument("behaviour " + std::to_string(b) + " has no controller");
    }
    states_.emplace_back(static_cast<std::size_t>(plant_.state_size(b)));
  }
  const auto count = static_cast<std::size_t>(n);
  valid_.assign(count, 0);
  results_.assign(count, StepResult{});
  counts_.driven.assign(count, 0);
  counts_.invalid.assign(count, 0);
  counts_.irrelevant.assign(count, 0);
  counts_.terminal.assign(count, 0);
  action_.assign(static_cast<std::size_t>(plant_.action_size()), 0.0);
  actual_ = action_;
  proposal_ = action_;
}

void ControlLoop::set_pace(double seconds) {
  period_ = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(seconds));
}

int ControlLoop::step() {
  if (realtime_) std::this_thread::sleep_until(start_ + static_cast<long>(counts_.steps) * period_);
  const int driver = arbiter_ ? arbiter_(plant_) : 0;
  if (driver < 0 || driver >= plant_.behaviour_count()) {
    throw std::out_of_range("the arbiter chose behaviour " + std::to_string(driver) + " of " +
                            std::to_string(plant_.behaviour_count()));
  }
  // Fig 3.7: measure (every behaviour), act (the driver), apply for one period, measure again.
  const std::size_t n = controllers_.size(), d = static_cast<std::size_t>(driver);
  for (std::size_t b = 0; b < n; ++b) {
    const auto s = plant_.state(static_cast<int>(b));
    states_[b].assign(s.begin(), s.end());
    valid_[b] = plant_.state_valid(static_cast<int>(b)) ? 1 : 0;
  }
  controllers_[d]->act(states_[d], action_);
  // §5.4: the controller's own filter may have changed its proposal ...
  const auto filtered = controllers_[d]->filtered_proposal();
  last_filtered_ = filtered.size() == action_.size();
  if (last_filtered_) {
    proposal_.assign(filtered.begin(), filtered.end());
  } else {
    proposal_ = action_;
  }
  // ... and the plant's safety system may refuse the action.
  actual_ = action_;
  last_vetoed_ = plant_.veto(action_, actual_);
  if (!last_vetoed_) actual_ = action_;
  plant_.step(actual_, results_);
  ++counts_.steps;
  ++counts_.driven[d];
  if (last_vetoed_) ++counts_.vetoed;
  if (last_filtered_) ++counts_.filtered;
  // Every behaviour learns from the step, whoever drove it (§6.6), unless told otherwise.
  for (std::size_t b = 0; b < n; ++b) {
    const StepResult& r = results_[b];
    if (valid_[b] == 0) ++counts_.invalid[b];
    if (r.irrelevant) ++counts_.irrelevant[b];
    if (r.terminal) ++counts_.terminal[b];
    if (sharing_ == Sharing::driver_only && b != d) continue;
    const auto next = plant_.state(static_cast<int>(b));
    if ((last_vetoed_ || last_filtered_) && b == d) {
      controllers_[b]->observe_vetoed(states_[b], proposal_, actual_, next, r,
                                      plant_.vetoed_reward(driver, proposal_, r), valid_[b] != 0);
    } else {
      controllers_[b]->observe(states_[b], actual_, next, r, valid_[b] != 0);
    }
  }
  return driver;
}

}  // namespace wirefit::sim
