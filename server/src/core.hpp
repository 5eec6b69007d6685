#pragma once
// The transport-independent think server: sessions (a learner, its replay
// buffer, queue and experience log each), the think threads that share them,
// persistence and the session counters. Its parts live in files of their
// own: the session registry (core.cpp), the store (store.cpp), the think
// scheduler and publishing (think_scheduler.cpp) and one table of counters
// behind /metrics and /status (core_report.cpp), over session.hpp. A transport (UDP today; DDS next)
// feeds it through `open` and `ingest` and delivers what it publishes
// through `Delivery`; per-client state (addresses, sequence numbers,
// acknowledgements) is the transport's.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <ostream>
#include <span>
#include <string>
#include <deque>
#include <thread>
#include <vector>

#include "wirefit/common/snapshot.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/server/server.hpp"

namespace wirefit::server {

struct Session;

/// What a transport does with what the core publishes.
class Delivery {
 public:
  virtual ~Delivery() = default;
  /// A new snapshot of `session` (SNAPSHOT.md bytes). `complete`: it covers
  /// every experience ingested so far (and, budgeted, thought about all of
  /// them), so the transport may acknowledge its clients' experiences.
  /// Called on the thread that called Core::publish.
  virtual void deliver(std::uint32_t session, std::uint64_t snapshot_id,
                       std::span<const std::uint8_t> snapshot, bool complete) = 0;
  /// Thinking met the budget of `session`: call Core::publish for it soon on
  /// the delivering thread. Called from a think thread; must not block.
  virtual void publish_soon(std::uint32_t session) = 0;
  /// More of `session`'s experiences became durable (Core::durable): tell its
  /// clients soon. Called from the commit thread; must not block.
  virtual void durable_soon(std::uint32_t session) = 0;
  /// A session that Core::open answered `pending` for was made (`created`)
  /// or could not be. Called from the creation thread; must not block.
  virtual void session_opened(std::uint32_t session, bool created) = 0;
};

class Core {
 public:
  /// Restores every session in `options.data_dir`. Throws std::runtime_error
  /// when the data directory cannot be used.
  explicit Core(const ServerOptions& options);
  ~Core();

  /// Start the think threads and the persistence thread; `delivery` outlives them.
  void start(Delivery& delivery);
  /// Stop thinking, flush every log and write every snapshot. Idempotent.
  void stop();

  enum class Open : std::uint8_t { known, created, pending, wrong_shape, full, over_budget, failed };
  /// A client HELLO for `session`: check it against the session's
  /// (PROTOCOL.md §4), or have the session made with its parameters. Once
  /// started, the core makes sessions on a thread of its own (allocating,
  /// opening and restoring files take time a receiving thread must not
  /// spend): `pending`, then Delivery::session_opened; before start, at once
  /// (`created`). Never blocks on a disk.
  Open open(std::uint32_t session, const proto::Hello& hello);
  bool known(std::uint32_t session) const { return find(session) != nullptr; }
  /// The HELLO a server answers for a known session; false if unknown.
  bool answer(std::uint32_t session, proto::Hello& out) const;
  /// Check, log and queue a batch from client `client` (its sender id) for
  /// the thinkers. Experiences the session already has from that client (by
  /// the client's numbering: a resend after a restart) are skipped and
  /// counted as duplicates. `accepted` is how many passed the checks
  /// (refusals are counted by Status). Returns unknown_session or
  /// wrong_shape when the batch cannot be used. Experiences of one session
  /// come from one thread at a time.
  proto::DecodeError ingest(std::uint32_t session, std::uint32_t client, const proto::ExperienceBatchView& batch,
                            std::uint64_t& accepted);
  /// PROTOCOL.md §6: every experience of `client` numbered below this that
  /// the session received is durable (fsynced into its log; without a data
  /// directory, received).
  std::uint64_t durable(std::uint32_t session, std::uint32_t client) const;
  /// The client can no longer send its numbers below `lowest` (its HEARTBEAT): stop waiting for the
  /// missing ones (counted).
  void forget_below(std::uint32_t session, std::uint32_t client, std::uint64_t lowest);
  /// Whether every session can persist now; otherwise why not (for /healthz).
  bool healthy(std::string& why) const;
  /// Publish `session`'s weights through `delivery` if they changed.
  void publish(std::uint32_t session, Delivery& delivery);
  void publish_all(Delivery& delivery);
  /// The quality figure of `session`'s weights last published: the root mean square advantage-learning
  /// error over its newest 256 experiences (Learner::recent_error; lower is better); NaN until known.
  double quality(std::uint32_t session) const;
  /// Experiences `session` has stored so far (0 when unknown).
  std::uint64_t stored(std::uint32_t session) const;
  /// Population-based training: learn on from `weights` (a better server's) at `factor` times this
  /// session's learning rate (kept in [1e-4, 1]); the replay buffer and counters stay. False when the
  /// session is unknown or the weights are not of its shape.
  bool adopt(std::uint32_t session, const Snapshot& weights, double factor);
  /// Sessions and their ids, for heartbeats.
  std::vector<std::uint32_t> sessions() const;

  void write_metrics(std::ostream& out) const;
  /// One JSON object per session.
  nlohmann::json status() const;
  int think_threads() const noexcept { return think_threads_; }
  /// What a session with this HELLO would reserve, in bytes (ServerOptions::session_memory).
  std::size_t reservation(const proto::Hello& hello) const noexcept;
  /// The memory budget of all sessions, what they reserve, and HELLOs refused for memory.
  std::size_t memory_budget() const noexcept { return memory_budget_; }
  std::size_t memory_reserved() const noexcept { return reserved_.load(std::memory_order_relaxed); }
  std::uint64_t refused_for_memory() const noexcept { return refused_memory_.load(std::memory_order_relaxed); }
  /// Sessions being made on the creation thread.
  std::size_t pending_sessions() const {
    std::lock_guard lock(index_mutex_);
    return pending_.size();
  }

 private:
  Session* find(std::uint32_t id) const;
  /// Making a session, in three steps. With index_mutex_ held: whether a
  /// session of this HELLO may be made (`why` full or over_budget when not);
  /// if so, its bytes are reserved and its HELLO (the replay capacity capped)
  /// is `hello`.
  bool admit(std::uint32_t id, proto::Hello& hello, std::size_t& bytes, Open& why);
  /// Without a lock: build it (allocations, files, what they restore). Throws.
  std::unique_ptr<Session> build(std::uint32_t id, const proto::Hello& hello, bool from_disk, std::size_t bytes);
  /// With index_mutex_ held: make it known to every thread.
  Session* install(std::unique_ptr<Session> session, bool from_disk);
  /// All three at once (before any thread runs); nullptr with `why` set when none may be made.
  Session* create(std::uint32_t id, proto::Hello hello, bool from_disk, Open& why);
  void creation_loop();
  /// Count and (rate-limited) log a session that could not be built.
  void creation_failed(std::uint32_t id, const char* why);
  /// Experiences a session's queue holds (ServerOptions::queue_capacity and queue_bytes).
  std::size_t queue_capacity(const proto::Hello& hello) const noexcept;
  void restore_all();
  void persist(Session& s);
  bool commit(Session& s);
  void commit_loop();
  void think_loop(int thread);
  bool think_once(Session& s);
  std::string session_dir(std::uint32_t id) const;

  ServerOptions options_;
  std::size_t memory_budget_ = 0;
  std::atomic<std::size_t> reserved_{0};
  std::atomic<std::uint64_t> refused_memory_{0};
  std::atomic<std::uint64_t> failed_creations_{0};
  int think_threads_ = 1;
  Delivery* delivery_ = nullptr;
  std::vector<std::unique_ptr<Session>> slots_;   // fixed size; filled in order, never removed
  std::atomic<std::size_t> session_count_{0};
  mutable std::mutex index_mutex_;                // guards index_ and session creation
  std::map<std::uint32_t, Session*> index_;
  struct Creation {
    std::uint32_t id;
    proto::Hello hello;
    std::size_t bytes;
  };
  std::map<std::uint32_t, proto::Hello> pending_;  // sessions being made, with their HELLOs (index_mutex_)
  std::deque<Creation> creations_;                 // what the creation thread has still to make (index_mutex_)
  std::condition_variable creation_wake_;
  std::thread creator_;
  std::vector<std::thread> thinkers_;
  std::thread persister_, committer_;
  std::atomic<bool> running_{false};
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  std::mutex persist_mutex_;
  std::condition_variable persist_wake_;
};

}  // namespace wirefit::server
