#include "wirefit/common/wire_fitter.hpp"

namespace wirefit {
namespace {

// Central-difference step for the finite-difference derivatives (§4.4.8):
// near the cube root of machine epsilon scaled to the unit range of the wires.
constexpr double kDifferenceStep = 1e-6;

// Q after adding `delta` to component `index` of the wire array.
double perturbed_q(const WireFitter& fitter, const double* wires, const double* action, int index,
                   double delta) noexcept {
  // Stack copy: wires are at most a few hundred values. The caller has
  // bounded sizes through parameter validation.
  constexpr int kMaxOutputs = 1024;
  double copy[kMaxOutputs];
  const int n = fitter.outputs();
  for (int k = 0; k < n; ++k) copy[k] = wires[k];
  copy[index] += delta;
  return wire_fit(fitter, copy, action).q;
}

double central_difference(const WireFitter& fitter, const double* wires, const double* action,
                          int index) noexcept {
  const double plus = perturbed_q(fitter, wires, action, index, kDifferenceStep);
  const double minus = perturbed_q(fitter, wires, action, index, -kDifferenceStep);
  return (plus - minus) / (2.0 * kDifferenceStep);
}

}  // namespace

int top_wire(const WireFitter& fitter, const double* wires) noexcept {
  const int stride = fitter.stride();
  int best = 0;
  double best_q = wires[fitter.actions];
  for (int i = 1; i < fitter.wires; ++i) {
    const double q = wires[i * stride + fitter.actions];
    if (q > best_q) {
      best_q = q;
      best = i;
    }
  }
  return best;
}

double wire_distance(const WireFitter& fitter, const double* wires, const double* action, int i,
                     double max_q) noexcept {
  const double* wire = wires + i * fitter.stride();
  double squared = 0.0;
  for (int j = 0; j < fitter.actions; ++j) {
    const double d = action[j] - wire[j];
    squared += d * d;
  }
  return squared + fitter.smoothing * (max_q - wire[fitter.actions]) + fitter.epsilon;
}

WireFitSums wire_fit(const WireFitter& fitter, const double* wires, const double* action) noexcept {
  WireFitSums sums;
  sums.top = top_wire(fitter, wires);
  sums.max_q = wires[sums.top * fitter.stride() + fitter.actions];
  for (int i = 0; i < fitter.wires; ++i) {
    const double inverse = 1.0 / wire_distance(fitter, wires, action, i, sums.max_q);
    sums.wsum += wires[i * fitter.stride() + fitter.actions] * inverse;
    sums.norm += inverse;
  }
  sums.q = sums.wsum / sums.norm;  // Eq 3.1
  return sums;
}

void wire_partials(const WireFitter& fitter, const double* wires, const double* action,
                   const WireFitSums& sums, DerivativeMode mode, double* partials) noexcept {
  const int stride = fitter.stride();
  const double c = fitter.smoothing;
  for (int i = 0; i < fitter.wires; ++i) {
    const double* wire = wires + i * stride;
    double* out = partials + i * stride;
    const bool numeric = mode == DerivativeMode::finite_difference_all ||
                         (mode == DerivativeMode::finite_difference_top && i == sums.top);
    if (numeric) {
      for (int j = 0; j <= fitter.actions; ++j) {
        out[j] = central_difference(fitter, wires, action, i * stride + j);
      }
      continue;
    }
    const double distance = wire_distance(fitter, wires, action, i, sums.max_q);
    const double q_i = wire[fitter.actions];
    double denominator = sums.norm * distance;
    denominator *= denominator;
    // Eq 3.5: dQ/du_ij = (wsum - norm q_i) 2 (u_ij - u_j) / (norm d_i)^2.
    const double generic = (sums.wsum - sums.norm * q_i) * 2.0 / denominator;
    for (int j = 0; j < fitter.actions; ++j) out[j] = generic * (wire[j] - action[j]);
    // Eq 3.4: dQ/dq_i = (norm (d_i + q_i c) - wsum c) / (norm d_i)^2.
    out[fitter.actions] = (sums.norm * (distance + q_i * c) - sums.wsum * c) / denominator;
  }
}

double wire_fit_update(const WireFitter& fitter, const double* wires, const double* action,
                       double q_new, DerivativeMode mode, double* new_wires) noexcept {
  const WireFitSums sums = wire_fit(fitter, wires, action);
  wire_partials(fitter, wires, action, sums, mode, new_wires);
  const double delta_q = q_new - sums.q;
  const int n = fitter.outputs();
  // Eq 3.2 and 3.3: each component moves by delta Q times its partial derivative.
  for (int k = 0; k < n; ++k) new_wires[k] = wires[k] + delta_q * new_wires[k];
  return sums.q;
}

}  // namespace wirefit
