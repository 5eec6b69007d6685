#pragma once
/// @file
/// A vectorisable tanh for the network (§5.5: the thesis found tanh to be
/// over 90% of learning time and replaced it with a fast exponential,
/// Schraudolph 1999). This one keeps near double accuracy: exp by range
/// reduction to [-ln2/2, ln2/2], a degree-11 Taylor polynomial, and an
/// exponent built from bits, all branch-free so that loops over it vectorise.
/// Measured maximum absolute error against std::tanh: see tests/unit/fast_tanh_test.cpp.

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>

namespace wirefit {

/// e^y for y in [0, 40], branch-free. Real-time safe.
inline double fast_exp_bounded(double y) noexcept {
  constexpr double log2e = 1.4426950408889634074;
  constexpr double ln2_hi = 6.93147180369123816490e-01;  // high bits of ln 2 (fdlibm split)
  constexpr double ln2_lo = 1.90821492927058770002e-10;
  constexpr double shifter = 0x1.8p52;                    // rounds to an integer in the low mantissa bits
  const double t = y * log2e + shifter;
  const double n = t - shifter;                           // nearest integer to y / ln 2
  const double r = (y - n * ln2_hi) - n * ln2_lo;         // |r| <= ln2 / 2
  // Taylor series of e^r to degree 11: truncation error below 2e-16 relative.
  double p = 1.0 / 39916800.0;
  p = p * r + 1.0 / 3628800.0;
  p = p * r + 1.0 / 362880.0;
  p = p * r + 1.0 / 40320.0;
  p = p * r + 1.0 / 5040.0;
  p = p * r + 1.0 / 720.0;
  p = p * r + 1.0 / 120.0;
  p = p * r + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  // The low 12 bits of t's representation hold n; build 2^n from them.
  const std::uint64_t scale_bits = (std::bit_cast<std::uint64_t>(t) + 1023u) << 52;
  return p * std::bit_cast<double>(scale_bits);
}

/// tanh(x) = sign(x) (1 - 2 / (e^{2|x|} + 1)), with |x| clamped to 20
/// (tanh(20) rounds to 1 in double). Real-time safe.
inline double fast_tanh(double x) noexcept {
  const double a = std::min(std::fabs(x), 20.0);
  const double e = fast_exp_bounded(2.0 * a);
  return std::copysign(1.0 - 2.0 / (e + 1.0), x);
}

/// In-place tanh over n values, either fast or std::tanh.
inline void tanh_inplace(double* values, int n, bool fast) noexcept {
  if (fast) {
    for (int i = 0; i < n; ++i) values[i] = fast_tanh(values[i]);
  } else {
    for (int i = 0; i < n; ++i) values[i] = std::tanh(values[i]);
  }
}

}  // namespace wirefit
