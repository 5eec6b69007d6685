#pragma once
// The think scheduler: think threads that give every session of the registry
// one round of its engine in turn (§5.2), and publishing each session's
// weights with their quality figure to the delivery paths.

#include <condition_variable>
#include <cstdint>
#include <mutex>

#include "wirefit/common/snapshot.hpp"
#include "wirefit/common/workers.hpp"
#include "wirefit/server/options.hpp"

#include "delivery.hpp"

namespace wirefit::server {

struct Session;
class SessionRegistry;

class ThinkScheduler {
 public:
  ThinkScheduler(const ServerOptions& options, const SessionRegistry& registry);
  ~ThinkScheduler();
  ThinkScheduler(const ThinkScheduler&) = delete;
  ThinkScheduler& operator=(const ThinkScheduler&) = delete;

  int threads() const noexcept { return threads_; }
  /// Start the think threads; `delivery` (Delivery::publish_soon) outlives them.
  void start(Delivery& delivery);
  /// Stop and join them. Idempotent.
  void stop();
  /// Experiences arrived: have a resting think thread look now.
  void wake() noexcept { wake_.notify_one(); }

  /// Publish `s`'s weights through `delivery` if they changed.
  static void publish(Session& s, Delivery& delivery);
  /// Population-based training: learn on from `weights` at `factor` times the
  /// session's learning rate (kept in [1e-4, 1]). False when not of its shape.
  static bool adopt(Session& s, const Snapshot& weights, double factor);

 private:
  void loop(int thread);
  bool think_once(Session& s);

  const ServerOptions& options_;
  const SessionRegistry& registry_;
  int threads_ = 1;
  Delivery* delivery_ = nullptr;
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  Workers workers_;  // the think threads
};

}  // namespace wirefit::server
