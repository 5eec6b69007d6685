// The fast tanh (§5.5) stays within 1e-13 of std::tanh everywhere.
#include "wirefit/common/fast_tanh.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace wirefit {
namespace {

TEST(FastTanh, MatchesStdTanhAcrossTheRange) {
  double worst = 0.0;
  for (double x = -25.0; x <= 25.0; x += 1.0 / 4096.0) {
    worst = std::max(worst, std::fabs(fast_tanh(x) - std::tanh(x)));
  }
  EXPECT_LT(worst, 1e-13);
  EXPECT_EQ(fast_tanh(0.0), 0.0);
  EXPECT_EQ(fast_tanh(1e300), 1.0);
  EXPECT_EQ(fast_tanh(-1e300), -1.0);
  EXPECT_LE(std::fabs(fast_tanh(1e-9) - 1e-9), 1e-16);
}

TEST(FastTanh, ExpIsAccurateOnItsDomain) {
  for (double y = 0.0; y <= 40.0; y += 0.001) {
    EXPECT_NEAR(fast_exp_bounded(y) / std::exp(y), 1.0, 1e-14) << y;
  }
}

}  // namespace
}  // namespace wirefit
