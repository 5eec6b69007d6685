// The real-time path allocates nothing: act (single-threaded and threaded),
// learn, think, the weight swap and the queue. Global operator new is
// replaced here to count allocations inside a scope.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <chrono>
#include <cstdlib>
#include <new>
#include <thread>
#include <utility>
#include <vector>

#include "../support/keys.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/client.hpp"
#include "wirefit/common/threaded_learner.hpp"
#include "wirefit/server/server.hpp"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
std::atomic<bool> g_one_thread{false};  // count only g_thread's allocations
std::atomic<std::thread::id> g_thread{};
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed) &&
      (!g_one_thread.load(std::memory_order_relaxed) || g_thread.load() == std::this_thread::get_id())) {
    g_allocations.fetch_add(1);
  }
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace wirefit {
namespace {

/// Counts allocations while alive: by every thread, or by this thread only.
class AllocationGuard {
 public:
  explicit AllocationGuard(bool this_thread_only = false) {
    g_allocations = 0;
    g_thread = std::this_thread::get_id();
    g_one_thread = this_thread_only;
    g_counting = true;
  }
  ~AllocationGuard() {
    g_counting = false;
    g_one_thread = false;
  }
  long count() const { return g_allocations.load(); }
};

// The counter itself works (so a zero below means something).
TEST(Allocation, GuardSeesAnAllocation) {
  AllocationGuard guard;
  std::vector<double>* volatile p = new std::vector<double>(3);
  delete p;
  EXPECT_GE(guard.count(), 1);
}

TEST(Allocation, LearnerActLearnThinkAllocateNothing) {
  for (auto kind : {ExplorationKind::uniform, ExplorationKind::gaussian, ExplorationKind::sinusoidal}) {
    for (auto mode : {DerivativeMode::approximate, DerivativeMode::finite_difference_top}) {
      LearnerParameters p;
      p.exploration.kind = kind;
      p.derivatives = mode;
      p.divergence.threshold = -2.0;  // also exercise the divergence reset inside act
      p.divergence.window = 10;
      Learner l(16, 4, p);
      // Replays through a transform chain (phantom targets, mirroring) too.
      TransformChain chain;
      chain.add(std::make_unique<RandomlyApplied>(
          [](MutableExperience& e) noexcept { e.action[0] = -e.action[0]; }, 0.5));
      if (mode == DerivativeMode::approximate) l.set_replay_transform(&chain);
      std::vector<double> s(16, 0.1), n(16, 0.2), a(4);
      ActResult r;
      AllocationGuard guard;
      for (int i = 0; i < 100; ++i) {
        ASSERT_EQ(l.act(s, a, &r), Status::ok);
        ASSERT_EQ(l.learn({s, a, n, -0.5}), Status::ok);
        l.think(5);
        ASSERT_EQ(l.learn_and_think({s, a, {}, -1.0, true}), Status::ok);
      }
      EXPECT_EQ(guard.count(), 0);
      EXPECT_GT(l.counters().divergence_resets, 0u);
    }
  }
}

// The modern learner's minibatch kernel, at the client's network size
// (action-conditioned values, the defaults, and values beside the actions)
// and a larger one: act, learn, think (batched updates, n-step returns,
// transformed replays) allocate nothing.
TEST(Allocation, ModernLearnerActLearnThinkAllocateNothing) {
  for (const auto& [hidden, conditioned] : {std::pair{64, true}, std::pair{64, false}, std::pair{256, false}}) {
    for (const int n_step : {1, 3}) {
      LearnerParameters p = modern_parameters();
      p.modern.conditioned = conditioned;
      p.hidden = hidden;
      p.modern.hidden2 = hidden;
      p.modern.n_step = n_step;
      p.modern.relevance = 4;
      p.modern.diversity = 0.01;
      p.scaling.mode = ScalingMode::none;
      p.divergence.threshold = -1e9;  // exercise the divergence reset inside act
      p.divergence.window = 10;
      Learner l(16, 4, p);
      TransformChain chain;
      chain.add(std::make_unique<RandomlyApplied>(
          [](MutableExperience& e) noexcept { e.action[0] = -e.action[0]; }, 0.5));
      if (n_step == 1) l.set_replay_transform(&chain);
      std::vector<double> s(16, 0.1), n(16, 0.2), a(4);
      ActResult r;
      AllocationGuard guard;
      for (int i = 0; i < 100; ++i) {
        ASSERT_EQ(l.act(s, a, &r), Status::ok);
        ASSERT_EQ(l.learn({s, a, n, -0.5}), Status::ok);
        l.think(p.modern.batch);
        ASSERT_EQ(l.learn_and_think({s, a, {}, -1.0, true}), Status::ok);
        l.train_newest({s, a, n, 0.5});
        EXPECT_TRUE(std::isfinite(l.error_of({s, a, n, 0.5})));
      }
      EXPECT_EQ(guard.count(), 0) << "hidden " << hidden << " conditioned " << conditioned << " n-step " << n_step;
      EXPECT_GT(l.counters().updates, 100u);
      EXPECT_GT(l.counters().divergence_resets, 0u);
    }
  }
}

TEST(Allocation, ThreadedActAndLearnAllocateNothing) {
  ThreadedOptions o;
  o.priority = ThinkPriority::normal;
  ThreadedLearner l(16, 4, {}, o);
  l.start();
  std::vector<double> s(16, 0.1), n(16, 0.2), a(4);
  {
    AllocationGuard guard;  // counts every thread, including the think thread
    // Act and learn until the think thread has replayed and published a few
    // times (bounded by a deadline), so both threads' steady state is counted.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    for (int i = 0; i < 2000 || (l.counters().swapped_in < 3 &&
                                 std::chrono::steady_clock::now() < deadline); ++i) {
      ASSERT_EQ(l.act(s, a), Status::ok);
      ASSERT_EQ(l.learn({s, a, n, -0.5}), Status::ok);
    }
    EXPECT_EQ(guard.count(), 0);
  }
  l.stop();
  EXPECT_GE(l.counters().swapped_in, 3u);
  EXPECT_GT(l.counters().replays, 0u);
}

// The robot's side of act-learn-think-C/S: act and learn on a remote Client
// allocate nothing while snapshots arrive from a server and are swapped in
// (the I/O thread may allocate; the control loop's thread must not).
TEST(Allocation, RemoteClientActAndLearnAllocateNothingWhileSnapshotsArrive) {
  server::ServerOptions so;
  so.key = wirefit::testing::test_key();
  so.listen = "127.0.0.1:0";
  so.http = "";
  so.think_threads = 1;
  so.publish_interval = std::chrono::milliseconds(2);
  server::Server server(so);
  server.start();
  ClientOptions o;
  o.state_size = 7;
  o.action_size = 2;
  o.parameters.replay_capacity = 1000;
  o.servers = {"udp://127.0.0.1:" + std::to_string(server.udp_port())};
  o.key = wirefit::testing::robot_key(o.session);
  o.unpinned = true;  // this server does not sign
  Client client(o);
  ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(5)));
  std::vector<double> s(7, 0.1), n(7, 0.2), a(2);
  std::vector<double> proposed(2), actual(2, 0.0);
  const std::uint64_t applied_before = client.stats().snapshots_applied;
  {
    AllocationGuard guard(true);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    for (int i = 0; i < 2000 || (client.stats().snapshots_applied < applied_before + 5 &&
                                 std::chrono::steady_clock::now() < deadline); ++i) {
      ASSERT_EQ(client.act(s, a), Status::ok);
      ASSERT_EQ(client.learn({s, a, n, -0.5}), Status::ok);
      ASSERT_EQ(client.learn_vetoed({s, a, actual, n, -0.5, -0.9}), Status::ok);
      if (i % 64 == 0) std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    EXPECT_EQ(guard.count(), 0);
  }
  EXPECT_GE(client.stats().snapshots_applied, applied_before + 5);
  server.stop();
}

}  // namespace
}  // namespace wirefit
