// The replay buffer keeps the newest experiences, counts what it overwrites,
// and samples uniformly.
#include "wirefit/common/replay_buffer.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace wirefit {
namespace {

TEST(ReplayBuffer, OverwritesTheOldestAndCountsIt) {
  ReplayBuffer b(1, 1, 3);
  for (int i = 0; i < 5; ++i) {
    const std::vector<double> s = {double(i)}, a = {0.0}, n = {double(i) + 0.5};
    b.add({s, a, n, -double(i), i == 4});
  }
  EXPECT_EQ(b.size(), 3u);
  EXPECT_EQ(b.added(), 5u);
  EXPECT_EQ(b.overwritten(), 2u);
  EXPECT_EQ(b.at(0).state[0], 2.0);
  EXPECT_EQ(b.at(2).state[0], 4.0);
  EXPECT_EQ(b.at(1).next_state[0], 3.5);
  EXPECT_EQ(b.at(1).reward, -3.0);
  EXPECT_FALSE(b.at(1).terminal);
  EXPECT_TRUE(b.at(2).terminal);
}

TEST(ReplayBuffer, SamplesUniformly) {
  ReplayBuffer b(1, 1, 10);
  for (int i = 0; i < 10; ++i) {
    const std::vector<double> s = {double(i)}, a = {0.0};
    b.add({s, a, s, 0.0});
  }
  Rng rng(1);
  std::vector<int> hits(10);
  const int draws = 100000;
  for (int i = 0; i < draws; ++i) ++hits[static_cast<std::size_t>(b.sample(rng).state[0])];
  for (int h : hits) EXPECT_NEAR(h, draws / 10, 500);  // about 5 standard deviations
}

}  // namespace
}  // namespace wirefit
