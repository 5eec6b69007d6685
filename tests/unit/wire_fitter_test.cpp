// Wire fitter (Eq 3.1-3.5, Appendix B) against hand-computed values and
// central finite differences.
#include "wirefit/common/wire_fitter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "wirefit/common/random.hpp"

namespace wirefit {
namespace {

std::vector<double> random_wires(const WireFitter& f, Rng& rng) {
  std::vector<double> w(static_cast<std::size_t>(f.outputs()));
  for (auto& v : w) v = rng.uniform(-1.0, 1.0);
  return w;
}

double q_at(const WireFitter& f, const std::vector<double>& wires, const std::vector<double>& u) {
  return wire_fit(f, wires.data(), u.data()).q;
}

// Central difference of Q in one wire component, with a step large enough
// to be clear of rounding and small enough for a smooth function.
double numeric_partial(const WireFitter& f, std::vector<double> wires, const std::vector<double>& u,
                       std::size_t k) {
  const double h = 1e-5;
  const double orig = wires[k];
  wires[k] = orig + h;
  const double plus = q_at(f, wires, u);
  wires[k] = orig - h;
  const double minus = q_at(f, wires, u);
  return (plus - minus) / (2 * h);
}

double relative_error(double a, double b) {
  return std::fabs(a - b) / std::max(1e-3, std::max(std::fabs(a), std::fabs(b)));
}

// Two wires in one action dimension, evaluated half-way: every term is small
// enough to work out on paper.
TEST(WireFitter, HandComputedTwoWireCase) {
  const WireFitter f{2, 1, 0.01, 1e-4};
  const std::vector<double> wires = {0.0, 0.5, 1.0, -0.5};  // (u0, q0), (u1, q1)
  const std::vector<double> u = {0.5};
  // d0 = 0.25 + 0 + 1e-4 = 0.2501; d1 = 0.25 + 0.01 * 1 + 1e-4 = 0.2601.
  EXPECT_DOUBLE_EQ(wire_distance(f, wires.data(), u.data(), 0, 0.5), 0.2501);
  EXPECT_DOUBLE_EQ(wire_distance(f, wires.data(), u.data(), 1, 0.5), 0.2601);
  // Q = 0.5 (1/d0 - 1/d1) / (1/d0 + 1/d1) = 0.5 (d1 - d0) / (d0 + d1) = 0.005 / 0.5102.
  const WireFitSums s = wire_fit(f, wires.data(), u.data());
  EXPECT_NEAR(s.q, 0.005 / 0.5102, 1e-15);
  EXPECT_EQ(s.top, 0);
  EXPECT_DOUBLE_EQ(s.max_q, 0.5);
  // Eq 3.5 for wire 1: (wsum - norm q1) 2 (u1 - u) / (norm d1)^2 with
  // wsum = 0.5/d0 - 0.5/d1, norm = 1/d0 + 1/d1.
  const double d0 = 0.2501, d1 = 0.2601;
  const double wsum = 0.5 / d0 - 0.5 / d1, norm = 1 / d0 + 1 / d1;
  std::vector<double> partials(4);
  wire_partials(f, wires.data(), u.data(), s, DerivativeMode::approximate, partials.data());
  EXPECT_NEAR(partials[2], (wsum + 0.5 * norm) * 2 * 0.5 / ((norm * d1) * (norm * d1)), 1e-12);
  // Eq 3.4 for wire 1: (norm (d1 + q1 c) - wsum c) / (norm d1)^2.
  EXPECT_NEAR(partials[3], (norm * (d1 - 0.005) - wsum * 0.01) / ((norm * d1) * (norm * d1)), 1e-12);
  EXPECT_NEAR(partials[3], 0.48059192627206226, 1e-12);
  EXPECT_NEAR(partials[2], 0.9607995327310322, 1e-12);
}

// Eq 3.4 and 3.5 are exact for every wire but the top one: compare with
// central differences on many random cases.
TEST(WireFitter, AnalyticPartialsMatchFiniteDifferencesExceptTopWire) {
  Rng rng(7);
  int compared = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const WireFitter f{1 + static_cast<int>(rng.below(9)), 1 + static_cast<int>(rng.below(4)),
                       0.01, 1e-4};
    const auto wires = random_wires(f, rng);
    std::vector<double> u(static_cast<std::size_t>(f.actions));
    for (auto& v : u) v = rng.uniform(-1.0, 1.0);
    const WireFitSums s = wire_fit(f, wires.data(), u.data());
    std::vector<double> partials(wires.size());
    wire_partials(f, wires.data(), u.data(), s, DerivativeMode::approximate, partials.data());
    for (int i = 0; i < f.wires; ++i) {
      for (int j = 0; j <= f.actions; ++j) {
        const std::size_t k = static_cast<std::size_t>(i * f.stride() + j);
        if (i == s.top && j == f.actions) continue;  // inexact by design (§4.4.8)
        const double numeric = numeric_partial(f, wires, u, k);
        EXPECT_LT(relative_error(partials[k], numeric), 1e-6)
            << "trial " << trial << " wire " << i << " component " << j;
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 1000);
}

// The approximate Eq 3.4 really is inexact for the top wire (so the test above
// skips something real), and the finite-difference modes fix it (§4.4.8).
TEST(WireFitter, FiniteDifferenceModesAreExactForTheTopWire) {
  Rng rng(11);
  int inexact = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const WireFitter f{5, 2, 0.1, 1e-4};
    const auto wires = random_wires(f, rng);
    const std::vector<double> u = {rng.uniform(-1, 1), rng.uniform(-1, 1)};
    const WireFitSums s = wire_fit(f, wires.data(), u.data());
    const std::size_t top_q = static_cast<std::size_t>(s.top * f.stride() + f.actions);
    const double numeric = numeric_partial(f, wires, u, top_q);
    std::vector<double> approx(wires.size()), top(wires.size()), all(wires.size());
    wire_partials(f, wires.data(), u.data(), s, DerivativeMode::approximate, approx.data());
    wire_partials(f, wires.data(), u.data(), s, DerivativeMode::finite_difference_top, top.data());
    wire_partials(f, wires.data(), u.data(), s, DerivativeMode::finite_difference_all, all.data());
    if (relative_error(approx[top_q], numeric) > 1e-3) ++inexact;
    EXPECT_LT(relative_error(top[top_q], numeric), 1e-6);
    for (std::size_t k = 0; k < wires.size(); ++k) {
      EXPECT_LT(relative_error(all[k], numeric_partial(f, wires, u, k)), 1e-6);
      if (k / static_cast<std::size_t>(f.stride()) != static_cast<std::size_t>(s.top)) {
        EXPECT_LT(relative_error(top[k], approx[k]), 1e-6);  // other wires stay analytic
      }
    }
  }
  EXPECT_GT(inexact, 50);
}

// §3.2: the interpolated maximum coincides with the highest wire. Eq 3.1 is
// stated in the limit epsilon -> 0+; with a finite epsilon the peak can sit a
// hair off the wire (lower wires pull at first order, the top wire's own
// distance only at second), so the property is checked with a tiny epsilon,
// and Q never exceeds max_i q_i for any epsilon (it is a weighted mean).
TEST(WireFitter, MaximumIsAtTheHighestWire) {
  Rng rng(3);
  for (int trial = 0; trial < 500; ++trial) {
    const WireFitter f{2 + static_cast<int>(rng.below(12)), 1 + static_cast<int>(rng.below(3)),
                       rng.uniform(0.0, 0.3), 1e-12};
    const WireFitter thesis{f.wires, f.actions, f.smoothing, 1e-4};
    const auto wires = random_wires(f, rng);
    const int top = top_wire(f, wires.data());
    const std::vector<double> u_top(wires.begin() + top * f.stride(),
                                    wires.begin() + top * f.stride() + f.actions);
    const double q_top = q_at(f, wires, u_top);
    EXPECT_LE(q_top, wires[static_cast<std::size_t>(top * f.stride() + f.actions)] + 1e-12);
    for (int probe = 0; probe < 200; ++probe) {
      std::vector<double> u(static_cast<std::size_t>(f.actions));
      for (std::size_t j = 0; j < u.size(); ++j) {
        // Half the probes near the top wire, half anywhere.
        u[j] = probe % 2 ? rng.uniform(-1, 1) : u_top[j] + rng.uniform(-0.05, 0.05);
      }
      EXPECT_LE(q_at(f, wires, u), q_top + 1e-9) << "trial " << trial;
      EXPECT_LE(q_at(thesis, wires, u),
                wires[static_cast<std::size_t>(top * f.stride() + f.actions)] + 1e-15);
    }
  }
}

// Eq 3.2/3.3: a small update moves Q(x, u) toward the target (the step is
// delta Q times the squared gradient norm, so it is first-order downhill), and
// the returned value is the old Q (Appendix B's contract).
TEST(WireFitter, UpdateMovesQTowardTheTarget) {
  Rng rng(5);
  for (int trial = 0; trial < 200; ++trial) {
    const WireFitter f{9, 2, 0.01, 1e-4};
    auto wires = random_wires(f, rng);
    for (std::size_t i = 0; i < wires.size(); ++i) wires[i] *= 0.5;
    const std::vector<double> u = {rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)};
    const double before = q_at(f, wires, u);
    const double target = before + (trial % 2 ? 1e-7 : -1e-7);
    std::vector<double> moved(wires.size());
    EXPECT_DOUBLE_EQ(wire_fit_update(f, wires.data(), u.data(), target,
                                     DerivativeMode::approximate, moved.data()),
                     before);
    const double after = q_at(f, moved, u);
    EXPECT_GT((after - before) * (target - before), 0.0) << "trial " << trial;
  }
}

}  // namespace
}  // namespace wirefit
