// Exploration strategies: rate, bounds and smoothness.
#include "wirefit/common/exploration.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace wirefit {
namespace {

TEST(Exploration, UniformReplacesTheActionAtTheConfiguredRate) {
  ExplorationParameters p;
  p.kind = ExplorationKind::uniform;
  p.probability = 0.1;
  Explorer e(p, 2);
  Rng rng(1);
  int explored = 0;
  for (int i = 0; i < 20000; ++i) {
    std::vector<double> a = {0.5, 0.5};
    if (e.perturb(a, rng)) {
      ++explored;
      for (double v : a) EXPECT_LE(std::fabs(v), 1.0);
    } else {
      EXPECT_EQ(a, (std::vector<double>{0.5, 0.5}));
    }
  }
  EXPECT_NEAR(explored, 2000, 200);
}

TEST(Exploration, GaussianStaysInRangeWithTheRightSpread) {
  ExplorationParameters p;
  p.kind = ExplorationKind::gaussian;
  p.sigma = 0.1;
  Explorer e(p, 1);
  Rng rng(2);
  double sum = 0, sum2 = 0;
  for (int i = 0; i < 20000; ++i) {
    std::vector<double> a = {0.0};
    e.perturb(a, rng);
    sum += a[0];
    sum2 += a[0] * a[0];
    std::vector<double> edge = {0.99};
    e.perturb(edge, rng);
    EXPECT_LE(edge[0], 1.0);
  }
  EXPECT_NEAR(sum / 20000, 0.0, 0.005);
  EXPECT_NEAR(std::sqrt(sum2 / 20000), 0.1, 0.005);
}

// §6.7.1: "a consistent series of smoothly varying actions".
TEST(Exploration, SinusoidalNoiseVariesSmoothly) {
  ExplorationParameters p;
  p.kind = ExplorationKind::sinusoidal;
  p.amplitude = 0.5;
  p.min_period = 10;
  p.max_period = 50;
  Explorer e(p, 1);
  Rng rng(3);
  double previous = 0.0, largest = 0.0, biggest_step = 0.0;
  for (int i = 0; i < 5000; ++i) {
    std::vector<double> a = {0.0};
    e.perturb(a, rng);
    if (i > 0) biggest_step = std::max(biggest_step, std::fabs(a[0] - previous));
    largest = std::max(largest, std::fabs(a[0]));
    previous = a[0];
  }
  EXPECT_GT(largest, 0.2);                                   // it explores
  EXPECT_LT(biggest_step, 2 * M_PI * 0.5 / 10 + 0.05);       // never faster than the shortest period allows
}

}  // namespace
}  // namespace wirefit
