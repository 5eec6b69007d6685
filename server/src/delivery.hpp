#pragma once
// What a transport does with what the think server's core publishes: the
// seam between the core (sessions, thinking, the store) and the delivery
// paths (the listener over UDP, DDS and the in-process bus).

#include <cstdint>
#include <functional>
#include <span>

namespace wirefit::server {

class Delivery {
 public:
  virtual ~Delivery() = default;
  /// A new snapshot of `session` (SNAPSHOT.md bytes). `complete`: it covers
  /// every experience ingested so far (and, budgeted, thought about all of
  /// them), so the transport may acknowledge its clients' experiences: each
  /// client's numbered below `received_below(its sender id)`, a prefix
  /// (PROTOCOL.md §4). Called on the thread that called Core::publish, with
  /// the session's ingest side locked (`received_below` reads it).
  using ReceivedBelow = std::function<std::uint64_t(std::uint32_t client)>;
  virtual void deliver(std::uint32_t session, std::uint64_t snapshot_id, std::span<const std::uint8_t> snapshot,
                       bool complete, const ReceivedBelow& received_below) = 0;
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

}  // namespace wirefit::server
