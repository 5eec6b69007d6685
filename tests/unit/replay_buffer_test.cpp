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

// A lazy buffer holds exactly what an eager one holds, in the same order,
// while its memory follows what it stores: 256 experiences, then doubling
// up to the capacity.
TEST(ReplayBuffer, ALazyBufferGrowsAsItFillsAndHoldsWhatAnEagerOneHolds) {
  ReplayBuffer eager(2, 1, 1000), lazy(2, 1, 1000, ReplayGrowth::lazy);
  const std::size_t record = (2 * 2 + 1 + 2) * sizeof(double);
  EXPECT_EQ(eager.bytes(), 1000 * record);
  EXPECT_EQ(lazy.bytes(), 256 * record);
  EXPECT_EQ(ReplayBuffer::bytes_at_capacity(2, 1, 1000), 1000 * record);
  std::vector<std::size_t> allocated;
  for (int i = 0; i < 2500; ++i) {
    const std::vector<double> s = {double(i), -double(i)}, a = {0.25}, n = {double(i) + 0.5, 1.0};
    eager.add({s, a, n, -double(i), i % 7 == 0});
    lazy.add({s, a, n, -double(i), i % 7 == 0});
    if (allocated.empty() || allocated.back() != lazy.allocated()) allocated.push_back(lazy.allocated());
  }
  EXPECT_EQ(allocated, (std::vector<std::size_t>{256, 512, 1000}));
  EXPECT_EQ(lazy.bytes(), eager.bytes());
  ASSERT_EQ(lazy.size(), eager.size());
  EXPECT_EQ(lazy.overwritten(), eager.overwritten());
  for (std::size_t i = 0; i < lazy.size(); ++i) {
    EXPECT_EQ(lazy.at(i).state[1], eager.at(i).state[1]);
    EXPECT_EQ(lazy.at(i).next_state[0], eager.at(i).next_state[0]);
    EXPECT_EQ(lazy.at(i).terminal, eager.at(i).terminal);
  }
  EXPECT_EQ(lazy.growth_failures(), 0u);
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
