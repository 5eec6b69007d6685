#include "wirefit/common/exploration.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace wirefit {

Explorer::Explorer(const ExplorationParameters& parameters, int action_size)
    : parameters_(parameters),
      oscillators_(static_cast<std::size_t>(action_size)),
      drift_(static_cast<std::size_t>(action_size), 0.0) {}

void Explorer::retune(Oscillator& oscillator, Rng& rng) const noexcept {
  // New period drawn log-uniformly so that slow and fast motions are equally likely.
  const double lo = std::log(parameters_.min_period);
  const double hi = std::log(parameters_.max_period);
  oscillator.frequency = 1.0 / std::exp(rng.uniform(lo, hi));
  oscillator.target_amplitude = rng.uniform(0.0, parameters_.amplitude);
}

double Explorer::next_sigma() noexcept {
  const ExplorationParameters& p = parameters_;
  if (p.decay_acts <= 0.0) return p.sigma;
  const double sigma = p.sigma_final + (p.sigma - p.sigma_final) * std::exp(-explored_ / p.decay_acts);
  explored_ += 1.0;
  return sigma;
}

bool Explorer::perturb(std::span<double> action, Rng& rng) noexcept {
  if (!enabled_) return false;
  switch (parameters_.kind) {
    case ExplorationKind::none:
      return false;
    case ExplorationKind::uniform:
      // §3.4: "performing actions drawn from the uniform random distribution 10% of the time".
      if (rng.uniform() >= parameters_.probability) return false;
      for (double& a : action) a = rng.uniform(-1.0, 1.0);
      return true;
    case ExplorationKind::gaussian: {
      // §6.4.1: Gaussian noise added to the action suggested by the learner.
      const double sigma = next_sigma();
      for (double& a : action) a = std::clamp(a + sigma * rng.normal(), -1.0, 1.0);
      return true;
    }
    case ExplorationKind::sinusoidal:
      // §6.7.1: "adding varying magnitude and frequency sinusoidal functions, so that a
      // consistent series of smoothly varying actions is generated". The phase is
      // continuous across retunes and the amplitude glides to its new value, so the
      // noise never jumps.
      for (std::size_t j = 0; j < action.size(); ++j) {
        Oscillator& o = oscillators_[j];
        if (o.frequency == 0.0 || rng.uniform() < parameters_.retune_probability) retune(o, rng);
        o.amplitude += 0.05 * (o.target_amplitude - o.amplitude);
        o.phase = std::fmod(o.phase + o.frequency, 1.0);
        const double noise = o.amplitude * std::sin(2.0 * std::numbers::pi * o.phase);
        action[j] = std::clamp(action[j] + noise, -1.0, 1.0);
      }
      return true;
    case ExplorationKind::correlated: {
      // Exact discretisation of an Ornstein-Uhlenbeck process at one act per
      // step: stationary N(0, sigma^2), correlation rho^k after k acts. The
      // noise starts at 0 and is not reset between episodes.
      const double rho = std::exp(-1.0 / parameters_.correlation_acts);
      const double innovation = next_sigma() * std::sqrt(1.0 - rho * rho);
      for (std::size_t j = 0; j < action.size(); ++j) {
        drift_[j] = rho * drift_[j] + innovation * rng.normal();
        action[j] = std::clamp(action[j] + drift_[j], -1.0, 1.0);
      }
      return true;
    }
  }
  return false;
}

}  // namespace wirefit
