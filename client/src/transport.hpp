#pragma once
/// @file
/// The seam between the client and a network transport, private to the
/// client library (a robot's build sees only wirefit/client.hpp). The client
/// owns the real-time side (acting, the experience queue, the weight
/// mailbox); a transport owns an I/O thread that drains the queue towards
/// its servers and offers the snapshots it receives back. `make_transport`
/// chooses one by the servers' scheme: the protocol's datagrams over UDP,
/// Cyclone DDS or an in-process bus (wirefit/link/link.hpp).

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "wirefit/client.hpp"
#include "wirefit/common/experience_queue.hpp"
#include "wirefit/common/snapshot.hpp"
#include "wirefit/link/url.hpp"
#include "wirefit/proto/datagram.hpp"

namespace wirefit {

/// What the client offers its transport. Called from the transport's I/O thread.
class TransportHost {
 public:
  virtual ~TransportHost() = default;
  /// The session's HELLO (shape and parameters), to announce to servers.
  virtual const proto::Hello& hello() const noexcept = 0;
  /// Take the oldest queued experience; false when none is waiting.
  virtual bool next_experience(ExperienceRecord& out) noexcept = 0;
  /// A complete reassembled snapshot: decoded as a whole, shape-checked and
  /// swapped in for `act` when ok; otherwise nothing changes.
  virtual SnapshotError offer_snapshot(std::span<const std::uint8_t> bytes) = 0;
  /// Id of the snapshot acted on (0 before any).
  virtual std::uint64_t applied_id() const noexcept = 0;
  /// The followed server says snapshot `snapshot_id` was trained on the
  /// first `experiences` experiences this client sent (PROTOCOL.md §4 HEARTBEAT).
  virtual void acknowledged(std::uint64_t experiences, std::uint64_t snapshot_id) = 0;
};

class Transport {
 public:
  virtual ~Transport() = default;
  /// Start the I/O thread. `host` outlives the transport's running time.
  virtual void start(TransportHost& host) = 0;
  /// Stop and join the I/O thread (sends what is queued first). Idempotent.
  virtual void stop() = 0;
  /// Send the queued experiences now (from a non-real-time thread).
  virtual void flush() = 0;
  /// The transport's counters.
  virtual void fill(ClientStats& stats) const noexcept = 0;
};

/// The protocol's transport to `servers` (PROTOCOL.md), over their scheme's
/// link. Throws std::invalid_argument for servers it cannot take,
/// std::runtime_error if one cannot be resolved or joined.
std::unique_ptr<Transport> make_datagram_transport(const ClientOptions& options, std::uint32_t client_id,
                                                   const std::vector<link::Url>& servers);

/// The servers' addresses (wirefit/link/url.hpp), or why they are not a
/// client's: one that does not parse, two schemes in one list (a client
/// follows one server's weights, over one transport), or more than one
/// DDS partition or bus (where the servers are found, §9).
std::string server_urls(std::span<const std::string> servers, std::vector<link::Url>& out);

/// The transport for `options.servers` (not empty), chosen by their scheme.
/// Throws std::invalid_argument when `server_urls` says why not.
std::unique_ptr<Transport> make_transport(const ClientOptions& options, std::uint32_t client_id);

}  // namespace wirefit
