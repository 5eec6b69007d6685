// Adaptive thinks per action (§5.2).
#include "wirefit/common/adaptive_thinks.hpp"

#include <gtest/gtest.h>

namespace wirefit {
namespace {

using std::chrono::milliseconds;

TEST(AdaptiveThinks, OverrunsThinkLessAndIdleThinksMore) {
  AdaptiveThinks a(milliseconds(100), 200, 1, 1000);
  EXPECT_LT(a.update(milliseconds(140)), 200);  // over 4/3 of the period
  EXPECT_EQ(a.overruns(), 1);
  const int after_overrun = a.thinks();
  EXPECT_EQ(a.update(milliseconds(100)), after_overrun);  // inside the band: no change
  EXPECT_GT(a.update(milliseconds(50)), after_overrun);   // under 2/3: more
}

// With think time measured, a loop whose other work takes 40 ms of a 100 ms
// period and 0.1 ms per think settles near the thinks that fill the budget.
TEST(AdaptiveThinks, SettlesToFillTheIdleTime) {
  AdaptiveThinks a(milliseconds(100), 10, 1, 100000);
  for (int i = 0; i < 50; ++i) {
    const auto think = std::chrono::microseconds(100) * a.thinks();
    a.update(milliseconds(40) + think, think);
  }
  const auto total = milliseconds(40) + std::chrono::microseconds(100) * a.thinks();
  EXPECT_LE(total, milliseconds(100));
  EXPECT_GE(total, milliseconds(70));
}

}  // namespace
}  // namespace wirefit
