// The act-to-think queue: FIFO, drop-oldest when full (counted), and no torn
// experience under a racing producer and consumer.
#include "wirefit/common/experience_queue.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <thread>
#include <vector>

namespace wirefit {
namespace {

TEST(ExperienceQueue, DropsTheOldestWhenFull) {
  ExperienceQueue q(2, 1, 4);
  for (int i = 0; i < 10; ++i) {
    const std::vector<double> s = {double(i), double(i)}, a = {0.5};
    q.push({s, a, s, double(i), i % 2 == 0});
  }
  EXPECT_EQ(q.pushed(), 10u);
  EXPECT_EQ(q.dropped(), 6u);
  ExperienceRecord r(2, 1);
  for (int i = 6; i < 10; ++i) {
    ASSERT_TRUE(q.pop(r));
    EXPECT_EQ(r.state[0], double(i));
    EXPECT_EQ(r.reward, double(i));
    EXPECT_EQ(r.terminal, i % 2 == 0);
  }
  EXPECT_FALSE(q.pop(r));
}

// A batch goes in after what was there, in order, and the oldest make room;
// a batch larger than the queue goes in one by one.
TEST(ExperienceQueue, PushAllKeepsOrderAndDropsTheOldestToMakeRoom) {
  ExperienceQueue q(2, 1, 4);
  const std::vector<double> a = {0.5};
  std::vector<std::vector<double>> states;
  for (int i = 0; i < 12; ++i) states.push_back({double(i), double(i)});
  auto view = [&](int i) { return ExperienceView{states[i], a, states[i], double(i)}; };
  for (int i = 0; i < 3; ++i) q.push(view(i));
  const std::vector<ExperienceView> batch{view(3), view(4), view(5)};
  q.push_all(batch);
  EXPECT_EQ(q.pushed(), 6u);
  EXPECT_EQ(q.dropped(), 2u);
  ExperienceRecord r(2, 1);
  for (int i = 2; i < 6; ++i) {
    ASSERT_TRUE(q.pop(r));
    EXPECT_EQ(r.reward, double(i));
  }
  EXPECT_FALSE(q.pop(r));
  const std::vector<ExperienceView> large{view(6), view(7), view(8), view(9), view(10)};
  q.push_all(large);
  EXPECT_EQ(q.dropped(), 3u);
  for (int i = 7; i < 11; ++i) {
    ASSERT_TRUE(q.pop(r));
    EXPECT_EQ(r.reward, double(i));
  }
}

// The consumer never sees the first of a pair before the second is in: when
// it pops an even id 2i, the producer has published 2i + 1 already. Bounded:
// 100000 pairs.
TEST(ExperienceQueue, APushedBatchIsPublishedWhole) {
  ExperienceQueue q(2, 1, 64);
  std::atomic<bool> done{false};
  bool whole = true;
  std::uint64_t popped = 0;
  std::thread consumer([&] {
    ExperienceRecord r(2, 1);
    while (true) {
      const bool finished = done.load();
      while (q.pop(r)) {
        ++popped;
        const auto id = static_cast<std::uint64_t>(r.reward);
        if (id % 2 == 0) whole &= q.pushed() >= id + 2;
      }
      if (finished) break;
    }
  });
  std::vector<double> s0(2), s1(2), a{0.5};
  constexpr int kPairs = 100000;
  for (int i = 0; i < kPairs; ++i) {
    std::fill(s0.begin(), s0.end(), double(2 * i));
    std::fill(s1.begin(), s1.end(), double(2 * i + 1));
    const std::array<ExperienceView, 2> pair{ExperienceView{s0, a, s0, double(2 * i)},
                                             ExperienceView{s1, a, s1, double(2 * i + 1)}};
    q.push_all(pair);
  }
  done = true;
  consumer.join();
  EXPECT_TRUE(whole);
  EXPECT_EQ(popped + q.dropped(), 2u * kPairs);
}

// Every value of an experience carries its sequence number; a torn read would
// show two numbers in one record. Bounded: 200000 pushes.
TEST(ExperienceQueue, ConcurrentUseNeverYieldsATornExperience) {
  constexpr int kState = 8;
  ExperienceQueue q(kState, 2, 16);
  std::atomic<bool> done{false};
  std::uint64_t popped = 0;
  double last = -1.0;
  bool ordered = true, consistent = true;
  std::thread consumer([&] {
    ExperienceRecord r(kState, 2);
    while (true) {
      const bool finished = done.load();
      while (q.pop(r)) {
        ++popped;
        const double id = r.reward;
        for (double v : r.state) consistent &= v == id;
        for (double v : r.next_state) consistent &= v == id;
        for (double v : r.action) consistent &= v == id;
        ordered &= id > last;
        last = id;
      }
      if (finished) break;
    }
  });
  std::vector<double> s(kState), a(2);
  constexpr int kPushes = 200000;
  for (int i = 0; i < kPushes; ++i) {
    std::fill(s.begin(), s.end(), double(i));
    std::fill(a.begin(), a.end(), double(i));
    q.push({s, a, s, double(i)});
  }
  done = true;
  consumer.join();
  EXPECT_TRUE(consistent);
  EXPECT_TRUE(ordered);
  EXPECT_EQ(popped + q.dropped(), static_cast<std::uint64_t>(kPushes));
}

}  // namespace
}  // namespace wirefit
