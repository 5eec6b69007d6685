#pragma once
/// @file
/// Eq 3.1 as the modern learner (Algorithm::modern) computes it, and its
/// exact gradient with respect to every wire component, for float (the
/// batched think kernel) and double (analysis). Two options generalise the
/// thesis's interpolation, both Q3C's (Korkmaz et al. 2025):
///
///   d_i = |u - u_i|^2 + c g_i + epsilon,   Q = sum_i w_i q_i / sum_i w_i,  w_i = 1 / d_i
///   g_i = max_j q_j - q_i                       (the thesis's, Eq 3.1)
///   g_i = (max_j q_j - q_i) / (max_j q_j - min_j q_j + 1e-6)   (relative smoothing)
///
/// and relevance filtering: only the `relevance` wires with the largest w_i
/// take part (0: all). Unlike Eq 3.4 and 3.5 (which the thesis's learner
/// keeps), the gradient here includes the dependence of d_i on max q and
/// min q, so it is the derivative of the Q computed, checked against finite
/// differences in tests/unit/batch_trainer_test.cpp. Allocation-free; the
/// caller gives scratch space for `wires` values.

#include <cmath>

namespace wirefit {

/// How the modern learner interpolates: the wire layout of WireFitter
/// (wire i at [i (actions + 1), (i + 1)(actions + 1)), value last).
struct ExactWireFit {
  int wires = 9;
  int actions = 1;
  double smoothing = 0.1;   ///< c
  double epsilon = 1e-4;
  bool relative = true;     ///< g_i over the values' range
  int relevance = 0;        ///< wires taking part; 0: all
  int stride() const noexcept { return actions + 1; }
  int outputs() const noexcept { return wires * (actions + 1); }
};

/// Q(x, u) between the wires `w` at action `u`; with `gradient` (outputs()
/// values), dQ/d(every wire component) in the wire layout. `weights` is
/// scratch of `wires` values (left holding w_i, 0 for a wire filtered out).
template <class T>
T wire_fit_exact(const ExactWireFit& f, const T* w, const T* u, T* gradient, T* weights) noexcept {
  const int n = f.wires, na = f.actions, stride = f.stride();
  int top = 0, bottom = 0;
  for (int i = 1; i < n; ++i) {
    const T q = w[i * stride + na];
    if (q > w[top * stride + na]) top = i;
    if (q < w[bottom * stride + na]) bottom = i;
  }
  const T max_q = w[top * stride + na], min_q = w[bottom * stride + na];
  const T range = f.relative ? max_q - min_q + T(1e-6) : T(1);
  const T c = static_cast<T>(f.smoothing) / range, eps = static_cast<T>(f.epsilon);
  for (int i = 0; i < n; ++i) {
    const T* wire = w + i * stride;
    T squared = 0;
    for (int j = 0; j < na; ++j) {
      const T d = u[j] - wire[j];
      squared += d * d;
    }
    weights[i] = T(1) / (squared + c * (max_q - wire[na]) + eps);
  }
  if (f.relevance > 0 && f.relevance < n) {
    // Keep the `relevance` largest weights: drop the smallest until that many remain.
    for (int dropped = 0; dropped < n - f.relevance; ++dropped) {
      int smallest = -1;
      for (int i = 0; i < n; ++i) {
        if (weights[i] > T(0) && (smallest < 0 || weights[i] < weights[smallest])) smallest = i;
      }
      weights[smallest] = T(0);
    }
  }
  T total = 0, weighted = 0;
  for (int i = 0; i < n; ++i) {
    total += weights[i];
    weighted += weights[i] * w[i * stride + na];
  }
  const T q = weighted / total;
  if (gradient == nullptr) return q;
  // rho_i = dQ/dd_i = w_i^2 (Q - q_i) / W; S = sum rho_i, Tm = sum rho_i (max - q_i).
  T s = 0, tm = 0;
  for (int i = 0; i < n; ++i) {
    const T* wire = w + i * stride;
    T* g = gradient + i * stride;
    const T rho = weights[i] * weights[i] * (q - wire[na]) / total;
    for (int j = 0; j < na; ++j) g[j] = rho * T(2) * (wire[j] - u[j]);  // dd_i/du_ij = 2 (u_ij - u_j)
    g[na] = weights[i] / total - c * rho;  // direct, and d_i through -c q_i
    s += rho;
    tm += rho * (max_q - wire[na]);
  }
  gradient[top * stride + na] += c * s;  // every d_i holds c max q
  if (f.relative) {
    // ... and the range's 1 / (max - min).
    const T r = c * tm / range;
    gradient[top * stride + na] -= r;
    gradient[bottom * stride + na] += r;
  }
  return q;
}

}  // namespace wirefit
