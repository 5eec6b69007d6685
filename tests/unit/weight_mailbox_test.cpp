// The wait-free weight handoff never gives the reader a mix of two weight sets.
#include "wirefit/common/weight_mailbox.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

namespace wirefit {
namespace {

TEST(WeightMailbox, ReaderSeesOnlyWholeSetsAndTheNewestEventually) {
  Network initial({7, 10, 27});
  WeightMailbox box(initial);
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (int version = 1; version <= 20000; ++version) {
      auto p = box.back().parameters();
      std::fill(p.begin(), p.end(), double(version));
      box.publish();
    }
    done = true;
  });
  bool whole = true, monotonic = true;
  double last = 0.0;
  while (!done.load()) {
    const Network& n = box.acquire();
    const double first = n.parameters()[0];
    for (double v : n.parameters()) whole &= v == first;
    monotonic &= first >= last;
    last = first;
  }
  writer.join();
  bool swapped = false;
  EXPECT_EQ(box.acquire(&swapped).parameters()[0], 20000.0);
  EXPECT_TRUE(whole);
  EXPECT_TRUE(monotonic);
  EXPECT_EQ(box.published(), 20000u);
}

}  // namespace
}  // namespace wirefit
