// ScalingMode::following: a scaling fixed from the first experiences widens
// when a later experience goes beyond it, and the network computes the same
// function of the raw signals afterwards (its input layer, and for the
// modern learner its wire values, rescaled); experiences beyond +-2 are
// counted under every scaling; online scaling only counts.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "wirefit/common/learner.hpp"
#include "wirefit/common/network.hpp"
#include "wirefit/common/parameters.hpp"

namespace wirefit {
namespace {

LearnerParameters with_scaling(LearnerParameters p, ScalingMode mode) {
  p.scaling.mode = mode;
  p.scaling.experiences = 10;
  p.thinks = 0;
  return p;
}

// The network's outputs at `state` (raw units).
std::vector<double> outputs_at(const Learner& learner, const std::vector<double>& state) {
  NetworkWorkspace ws(learner.network().shape());
  learner.network().forward(state.data(), ws);
  return {ws.outputs.begin(), ws.outputs.end()};
}

// Ten experiences with |x| <= 1 and |r| <= 0.5 fix the scaling at 1 and 4.
void fix_scaling(Learner& learner) {
  for (int i = 0; i < 10; ++i) {
    const double x = i % 2 == 0 ? 1.0 : -0.5, u = 0.1 * i, r = i == 3 ? -0.5 : 0.1;
    const std::vector<double> s{x, 0.5 * x}, a{u}, n{0.5 * x, x};
    ASSERT_EQ(learner.learn({s, a, n, r}), Status::ok);
  }
  ASSERT_TRUE(learner.scaling_fixed());
}

class Following : public ::testing::TestWithParam<Algorithm> {
 protected:
  LearnerParameters base() const {
    return GetParam() == Algorithm::modern ? modern_parameters() : LearnerParameters{};
  }
};

TEST_P(Following, AStateBeyondTheScalingWidensItAndTheFunctionStaysTheSame) {
  Learner learner(2, 1, with_scaling(base(), ScalingMode::following));
  fix_scaling(learner);
  EXPECT_DOUBLE_EQ(learner.network().input_scale()[0], 1.0);
  EXPECT_DOUBLE_EQ(learner.network().input_scale()[1], 1.0);
  const std::vector<std::vector<double>> probes{{0.3, -0.2}, {2.5, 0.7}, {-4.0, 1.0}};
  std::vector<std::vector<double>> before;
  for (const auto& p : probes) before.push_back(outputs_at(learner, p));
  // Component 0 reaches 5 (outside +-2, counted) in the next state; component 1 stays inside.
  const std::vector<double> s{0.5, 0.5}, a{0.0}, n{5.0, -0.8};
  ASSERT_EQ(learner.learn({s, a, n, 0.1}), Status::ok);
  EXPECT_DOUBLE_EQ(learner.network().input_scale()[0], 1.0 / 5.0);
  EXPECT_DOUBLE_EQ(learner.network().input_scale()[1], 1.0);
  EXPECT_EQ(learner.counters().inputs_outside, 1u);
  EXPECT_EQ(learner.counters().scaling_widened, 1u);
  for (std::size_t k = 0; k < probes.size(); ++k) {
    const std::vector<double> after = outputs_at(learner, probes[k]);
    for (std::size_t o = 0; o < after.size(); ++o) EXPECT_NEAR(after[o], before[k][o], 1e-12) << k << " " << o;
  }
  // Within the widened scaling nothing more happens.
  ASSERT_EQ(learner.learn({s, a, std::vector<double>{-4.0, 0.9}, 0.1}), Status::ok);
  EXPECT_EQ(learner.counters().scaling_widened, 1u);
  EXPECT_EQ(learner.counters().inputs_outside, 1u);
}

INSTANTIATE_TEST_SUITE_P(BothLearners, Following, ::testing::Values(Algorithm::thesis, Algorithm::modern),
                         [](const ::testing::TestParamInfo<Algorithm>& p) { return std::string(mode_name(p.param)); });

// The modern learner's values are linear in the rewards: a reward beyond +-2
// scaled widens the reward scale, and every wire value is multiplied by as
// much (the actions unchanged).
TEST(FollowingScaling, AModernLearnersLargerRewardRescalesTheWireValues) {
  Learner learner(2, 1, with_scaling(modern_parameters(), ScalingMode::following));
  fix_scaling(learner);
  EXPECT_DOUBLE_EQ(learner.reward_scale(), 2.0 / 0.5);
  const std::vector<double> probe{0.4, -0.3};
  const std::vector<double> before = outputs_at(learner, probe);
  const std::vector<double> s{0.2, 0.2}, a{0.0}, n{0.3, 0.3};
  ASSERT_EQ(learner.learn({s, a, n, 100.0}), Status::ok);  // 400 scaled: rho = 2 / 400
  const double rho = 2.0 / 400.0;
  EXPECT_DOUBLE_EQ(learner.reward_scale(), 4.0 * rho);
  EXPECT_EQ(learner.counters().scaling_widened, 1u);
  EXPECT_EQ(learner.counters().inputs_outside, 0u);
  const std::vector<double> after = outputs_at(learner, probe);
  const int stride = learner.network().shape().linear_stride;
  ASSERT_GT(stride, 0);
  for (std::size_t o = 0; o < after.size(); ++o) {
    const bool value = static_cast<int>(o) % stride == stride - 1;
    EXPECT_NEAR(after[o], value ? rho * before[o] : before[o], 1e-12) << o;
  }
}

// Online scaling stays fixed: it only counts the experiences beyond +-2.
TEST(FollowingScaling, OnlineScalingCountsButNeverWidens) {
  Learner learner(2, 1, with_scaling(modern_parameters(), ScalingMode::online));
  fix_scaling(learner);
  const std::vector<double> s{0.5, 0.5}, a{0.0};
  ASSERT_EQ(learner.learn({s, a, std::vector<double>{1.5, 0.0}, 0.1}), Status::ok);  // within +-2
  ASSERT_EQ(learner.learn({s, a, std::vector<double>{0.0, -3.0}, 100.0}), Status::ok);
  EXPECT_EQ(learner.counters().inputs_outside, 1u);
  EXPECT_EQ(learner.counters().scaling_widened, 0u);
  EXPECT_DOUBLE_EQ(learner.network().input_scale()[1], 1.0);
  EXPECT_DOUBLE_EQ(learner.reward_scale(), 4.0);
}

// The scaling mode travels in the record: its name and its range.
TEST(FollowingScaling, IsARecordedScalingMode) {
  EXPECT_STREQ(mode_name(ScalingMode::following), "following");
  EXPECT_EQ(mode_count(ScalingMode{}), 4);
  EXPECT_EQ(modern_parameters().scaling.mode, ScalingMode::following);
  EXPECT_EQ(LearnerParameters{}.scaling.mode, ScalingMode::none);  // the thesis's procedure
}

}  // namespace
}  // namespace wirefit
