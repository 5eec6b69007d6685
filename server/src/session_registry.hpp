#pragma once
// The session registry of the think server: which sessions exist, making
// them (from a client's HELLO on a thread of its own, or restored from the
// data directory), finding them, and the memory they reserve. A session is
// never removed: one found stays valid for the registry's life.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "wirefit/common/workers.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/server/options.hpp"

#include "delivery.hpp"

namespace wirefit::server {

struct Session;
class Store;

/// What a client's HELLO for a session comes to (Core::open).
enum class Open : std::uint8_t { known, created, pending, wrong_shape, full, over_budget, failed };

class SessionRegistry {
 public:
  /// `store` gives a session its files (Store::open); it outlives the registry.
  SessionRegistry(const ServerOptions& options, Store& store);
  ~SessionRegistry();
  SessionRegistry(const SessionRegistry&) = delete;
  SessionRegistry& operator=(const SessionRegistry&) = delete;

  /// Start the creation thread; `delivery` (Delivery::session_opened) outlives it.
  void start(Delivery& delivery);
  /// Stop it; what was still to be made is not, and its reservations go. Idempotent.
  void stop();

  /// A client HELLO for `session`: check it against the session's
  /// (PROTOCOL.md §4), or have the session made with its parameters: once
  /// started on the creation thread (`pending`, then
  /// Delivery::session_opened), before start at once (`created`).
  Open open(std::uint32_t session, const proto::Hello& hello);
  /// A session of the data directory, made at once (before start). nullptr
  /// with `why` set when none may be made; throws when its files cannot be used.
  Session* restore(std::uint32_t session, const proto::Hello& hello, Open& why);

  Session* find(std::uint32_t session) const;
  /// The sessions made so far, in the order they were: `at(i)` for i below
  /// `count()` (read once) is valid for the registry's life.
  std::size_t count() const noexcept { return count_.load(std::memory_order_acquire); }
  Session& at(std::size_t i) const noexcept { return *slots_[i]; }
  std::vector<std::uint32_t> ids() const;
  /// Sessions being made on the creation thread.
  std::size_t pending() const;

  /// What a session with this HELLO would reserve, in bytes (ServerOptions::session_memory).
  std::size_t reservation(const proto::Hello& hello) const noexcept;
  std::size_t memory_budget() const noexcept { return memory_budget_; }
  std::size_t memory_reserved() const noexcept { return reserved_.load(std::memory_order_relaxed); }
  std::uint64_t refused_for_memory() const noexcept { return refused_memory_.load(std::memory_order_relaxed); }

 private:
  /// Making a session, in three steps. With mutex_ held: whether a session of
  /// this HELLO may be made (`why` full or over_budget when not); if so, its
  /// bytes are reserved and its HELLO (the replay capacity capped) is `hello`.
  bool admit(std::uint32_t id, proto::Hello& hello, std::size_t& bytes, Open& why);
  /// Without a lock: build it (allocations, files, what they restore). Throws.
  std::unique_ptr<Session> build(std::uint32_t id, const proto::Hello& hello, bool from_disk, std::size_t bytes);
  /// With mutex_ held: make it known to every thread.
  Session* install(std::unique_ptr<Session> session, bool from_disk);
  /// All three at once, with mutex_ held; nullptr with `why` set when none may be made.
  Session* create(std::uint32_t id, proto::Hello hello, bool from_disk, Open& why);
  void creation_loop();
  /// Count and (rate-limited) log a session that could not be built.
  void creation_failed(std::uint32_t id, const char* why);
  /// Experiences a session's queue holds (ServerOptions::queue_capacity and queue_bytes).
  std::size_t queue_capacity(const proto::Hello& hello) const noexcept;

  const ServerOptions& options_;
  Store& store_;
  const std::size_t memory_budget_;
  std::atomic<std::size_t> reserved_{0};
  std::atomic<std::uint64_t> refused_memory_{0};
  std::atomic<std::uint64_t> failed_creations_{0};
  std::vector<std::unique_ptr<Session>> slots_;  // fixed size; filled in order, never removed
  std::atomic<std::size_t> count_{0};
  mutable std::mutex mutex_;  // guards index_, pending_, creations_ and making sessions
  std::map<std::uint32_t, Session*> index_;
  struct Creation {
    std::uint32_t id;
    proto::Hello hello;
    std::size_t bytes;
  };
  std::map<std::uint32_t, proto::Hello> pending_;  // sessions being made, with their HELLOs
  std::deque<Creation> creations_;                 // what the creation thread has still to make
  std::condition_variable wake_;
  Delivery* delivery_ = nullptr;
  Workers workers_;  // the creation thread
};

}  // namespace wirefit::server
