// The act-to-think queue: FIFO, drop-oldest when full (counted), and no torn
// experience under a racing producer and consumer.
#include "wirefit/common/experience_queue.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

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
