#pragma once
/// @file
/// Threads that run an owner's loop until the owner stops them: the one
/// start and stop of the in-process think thread (ThreadedLearner), the
/// server's think threads (ThinkScheduler), its committer and persister
/// (Store), its session creator (SessionRegistry) and its population rounds
/// (Population). The loops wait on their owner's own condition variable and
/// ask `running()`; `stop` clears it, lets the owner wake them and joins.

#include <atomic>
#include <functional>
#include <thread>
#include <utility>
#include <vector>

#include "wirefit/common/think_engine.hpp"

namespace wirefit {

class Workers {
 public:
  Workers() = default;
  /// The owner stops its workers before the state their loops read goes
  /// (its destructor calls its own stop); this one only joins what is left.
  ~Workers() { stop([] {}); }
  Workers(const Workers&) = delete;
  Workers& operator=(const Workers&) = delete;

  /// Starts `count` threads, the i-th running `loop(i)` at `priority`
  /// (§5.2: think below act). False, and nothing started, when they run.
  bool start(int count, const std::function<void(int)>& loop, ThinkPriority priority = ThinkPriority::normal) {
    if (running_.exchange(true, std::memory_order_acq_rel)) return false;
    for (int i = 0; i < count; ++i) {
      threads_.emplace_back([loop, i] { loop(i); });
      if (priority != ThinkPriority::normal) set_think_priority(threads_.back(), priority);
    }
    return true;
  }

  /// What the loops ask: false once `stop` has begun.
  bool running() const noexcept { return running_.load(std::memory_order_acquire); }

  /// Clears `running`, calls `wake` (which notifies the loops' condition
  /// variable while holding its mutex, so that no loop that saw `running`
  /// sleeps through the notice) and joins every thread. False when they
  /// were not running. Idempotent.
  bool stop(const std::function<void()>& wake) {
    if (!running_.exchange(false, std::memory_order_acq_rel)) return false;
    wake();
    for (std::thread& t : threads_) t.join();
    threads_.clear();
    return true;
  }

 private:
  std::atomic<bool> running_{false};
  std::vector<std::thread> threads_;
};

}  // namespace wirefit
