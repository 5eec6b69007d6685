#pragma once
/// @file
/// The wire fitter (§3.2, Appendix B): interpolates Q(x, u) between the wires
/// (u_i, q_i) that the network outputs for state x, and computes how each
/// wire must move so that Q(x, u) moves toward a new target.
///
/// Wires are laid out as the network's outputs: wire i occupies
/// [i*(actions+1), (i+1)*(actions+1)), its action components first, its
/// value last. The functions here hold no state, so they are thread-safe
/// (§5.6), allocate nothing and are real-time safe.

#include <span>

#include "wirefit/common/parameters.hpp"

namespace wirefit {

/// Sizes and constants of a wire fitter.
struct WireFitter {
  int wires = 9;
  int actions = 1;
  double smoothing = 0.01;  ///< c of Eq 3.1
  double epsilon = 1e-4;    ///< epsilon of Eq 3.1 (Appendix B: m_eps)

  int stride() const noexcept { return actions + 1; }
  /// Number of network outputs the wires occupy: wires * (actions + 1).
  int outputs() const noexcept { return wires * (actions + 1); }
};

/// Intermediate sums of Eq 3.1, reused by the partial derivatives.
struct WireFitSums {
  double q = 0.0;      ///< Q(x, u) = wsum / norm
  double wsum = 0.0;   ///< sum_i q_i / d_i
  double norm = 0.0;   ///< sum_i 1 / d_i
  double max_q = 0.0;  ///< max_i q_i
  int top = 0;         ///< index of the wire with the highest q (first on ties)
};

/// Index of the wire with the highest value: the greedy action is that wire's
/// action, since the interpolated maximum is always at the highest wire (§3.2).
int top_wire(const WireFitter& fitter, const double* wires) noexcept;

/// d_i = |u - u_i|^2 + c (max_j q_j - q_i) + epsilon.
double wire_distance(const WireFitter& fitter, const double* wires, const double* action, int i,
                     double max_q) noexcept;

/// Eq 3.1: Q(x, u) interpolated between the wires.
WireFitSums wire_fit(const WireFitter& fitter, const double* wires, const double* action) noexcept;

/// Partial derivatives of Q with respect to every wire component, written in
/// the wire layout into `partials` (outputs() values): Eq 3.5 for actions,
/// Eq 3.4 for values. `mode` chooses central finite differences for the top
/// wire or for every wire instead (§4.4.8).
void wire_partials(const WireFitter& fitter, const double* wires, const double* action,
                   const WireFitSums& sums, DerivativeMode mode, double* partials) noexcept;

/// Eq 3.2 and 3.3: new wires = wires + (q_new - Q(x, u)) * dQ/d(wire), written
/// to `new_wires` (outputs() values; may not alias `wires`). Returns the old Q.
/// This is step 3b of the training algorithm (Fig 3.9), as in Appendix B.
double wire_fit_update(const WireFitter& fitter, const double* wires, const double* action,
                       double q_new, DerivativeMode mode, double* new_wires) noexcept;

}  // namespace wirefit
