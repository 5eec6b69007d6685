#pragma once
/// @file
/// Exploration strategies applied to the greedy action in `act` (Fig 3.7 step e):
/// uniform random actions (§3.4), Gaussian noise (§6.4.1), smoothly varying
/// sinusoids of random magnitude and frequency (§6.7.1, after Saito and Fukuda),
/// and temporally correlated (Ornstein-Uhlenbeck) Gaussian noise.

#include <span>
#include <vector>

#include "wirefit/common/parameters.hpp"
#include "wirefit/common/random.hpp"

namespace wirefit {

/// Stateful explorer for one action vector. Construct (allocates), then
/// `perturb` is real-time safe.
class Explorer {
 public:
  Explorer(const ExplorationParameters& parameters, int action_size);

  /// Replace or perturb `action` in place; the result stays within [-1, 1].
  /// Returns true when the action differs from the greedy one on purpose.
  bool perturb(std::span<double> action, Rng& rng) noexcept;

  /// Turn exploration off or on without losing its state (e.g. for evaluation).
  void set_enabled(bool enabled) noexcept { enabled_ = enabled; }
  bool enabled() const noexcept { return enabled_; }
  const ExplorationParameters& parameters() const noexcept { return parameters_; }

 private:
  struct Oscillator {
    double phase = 0.0;
    double frequency = 0.0;   // cycles per act
    double amplitude = 0.0;
    double target_amplitude = 0.0;
  };
  void retune(Oscillator& oscillator, Rng& rng) const noexcept;

  ExplorationParameters parameters_;
  bool enabled_ = true;
  std::vector<Oscillator> oscillators_;
  std::vector<double> drift_;  // correlated: each component's current noise
  double explored_ = 0.0;      // exploring acts so far (ExplorationParameters::decay_acts)
  /// The standard deviation now (gaussian, correlated), and one act more.
  double next_sigma() noexcept;
};

}  // namespace wirefit
