#pragma once
// The transport-independent think server, in four parts that it owns and
// wires together: the session registry (session_registry.hpp: which sessions
// exist, making and finding them), the think scheduler (think_scheduler.hpp:
// the think threads, publishing), the store (store.hpp: the data directory,
// restore, group commit, snapshot files) and one metrics table
// (metrics_table.hpp: /metrics and /status). A transport (the listener, over
// UDP, DDS and an in-process bus) feeds it through `open` and `ingest` and
// delivers what it publishes through `Delivery`; per-client state
// (addresses, sequence numbers, acknowledgements) is the transport's. The
// marks of what each client sent, by its own numbering, are the core's
// (core.cpp).

#include <cstdint>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "wirefit/common/snapshot.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/server/options.hpp"

#include "delivery.hpp"
#include "metrics_table.hpp"
#include "session_registry.hpp"
#include "store.hpp"
#include "think_scheduler.hpp"

namespace wirefit::server {

struct Session;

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

  using Open = server::Open;
  /// A client HELLO for `session`: check it against the session's
  /// (PROTOCOL.md §4), or have the session made with its parameters. Once
  /// started, the core makes sessions on a thread of its own (allocating,
  /// opening and restoring files take time a receiving thread must not
  /// spend): `pending`, then Delivery::session_opened; before start, at once
  /// (`created`). Never blocks on a disk.
  Open open(std::uint32_t session, const proto::Hello& hello);
  bool known(std::uint32_t session) const { return registry_.find(session) != nullptr; }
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

  void write_metrics(std::ostream& out) const { metrics_.write_metrics(out); }
  /// One JSON object per session.
  nlohmann::json status() const { return metrics_.status(); }
  int think_threads() const noexcept { return scheduler_.threads(); }
  /// What a session with this HELLO would reserve, in bytes (ServerOptions::session_memory).
  std::size_t reservation(const proto::Hello& hello) const noexcept { return registry_.reservation(hello); }
  /// The memory budget of all sessions, what they reserve, and HELLOs refused for memory.
  std::size_t memory_budget() const noexcept { return registry_.memory_budget(); }
  std::size_t memory_reserved() const noexcept { return registry_.memory_reserved(); }
  std::uint64_t refused_for_memory() const noexcept { return registry_.refused_for_memory(); }
  /// Sessions being made on the creation thread.
  std::size_t pending_sessions() const { return registry_.pending(); }

 private:
  // Declared in the order they are made; they go in the reverse one (the
  // sessions, and with them their logs, before the store).
  ServerOptions options_;
  Store store_;
  SessionRegistry registry_;
  ThinkScheduler scheduler_;
  MetricsTable metrics_;
};

}  // namespace wirefit::server
