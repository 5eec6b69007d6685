#pragma once
/// @file
/// The servers a client sends to (PROTOCOL.md §6, several think servers):
/// named over UDP, found over a bus (§9), at most kMaxServers. Each has its
/// place in the client's numbering (what it was sent, what it made durable),
/// its identity (sender id, earlier instances, cookie, the restart
/// handshake's challenge and pairwise key) and its last quality figure. The
/// set says which one to follow; the transport follows it. The I/O thread's.

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "wirefit/link/link.hpp"
#include "wirefit/proto/auth.hpp"
#include "wirefit/proto/datagram.hpp"

namespace wirefit {

struct ServerEntry {
  link::Address address;
  std::int64_t heard_ns = 0;   // last valid datagram
  std::uint32_t sender = 0;    // its sender id (new with every start)
  bool compatible = true;      // its HELLO agreed with ours
  std::uint64_t cursor = 0;    // the number of the next experience to send it
  std::uint64_t durable = 0;   // it keeps every experience numbered below this (PROTOCOL.md §6)
  double quality = std::numeric_limits<double>::quiet_NaN();  // its last HEARTBEAT's (PROTOCOL.md §4)
  std::int64_t progress_ns = 0;  // when `durable` last moved (or the cursor was last rewound)
  proto::ReplayWindow window;  // the sequence numbers seen from this sender (PROTOCOL.md §8)
  proto::Cookie cookie{};      // what it asked this client to echo in its HELLO
  std::int64_t cookie_hello_ns = 0;  // when a new cookie last made this client send a HELLO at once
  // PROTOCOL.md §8: the challenge this client's HELLOs carry (a new one each time an instance is
  // verified) and the one before it (zeros: none); its COOKIEs echo one of them. The restart
  // handshake (pinned clients): the keys shared with the verified instance; its chunks and
  // heartbeats are checked under `pair->receive`, this client's batches and heartbeats to it are
  // tagged with `pair->transmit`.
  proto::Challenge challenge = proto::random_challenge(), previous_challenge{};
  std::optional<proto::PairKeys> pair;
  /// Whether a COOKIE's echoed challenge is one of this client's HELLOs to this server.
  bool answers_ours(const proto::Challenge& echoed) const noexcept {
    return echoed == challenge || (previous_challenge != proto::Challenge{} && echoed == previous_challenge);
  }
  // The sender ids of its earlier instances: their datagrams, replayed, are refused.
  std::array<std::uint32_t, 8> retired_ids{};
  std::size_t retired_next = 0;
  bool retired(std::uint32_t id) const noexcept {
    return id != 0 && std::find(retired_ids.begin(), retired_ids.end(), id) != retired_ids.end();
  }
  void retire(std::uint32_t id) noexcept {
    if (id == 0) return;
    retired_ids[retired_next] = id;
    retired_next = (retired_next + 1) % retired_ids.size();
  }
};

class ServerSet {
 public:
  static constexpr std::size_t kMaxServers = 16;  // servers a client finds on a bus and keeps

  explicit ServerSet(std::chrono::nanoseconds server_timeout) : timeout_ns_(server_timeout.count()) {
    servers_.reserve(kMaxServers);
  }

  std::vector<ServerEntry>& all() noexcept { return servers_; }
  const std::vector<ServerEntry>& all() const noexcept { return servers_; }
  ServerEntry& operator[](int index) { return servers_[static_cast<std::size_t>(index)]; }
  int size() const noexcept { return static_cast<int>(servers_.size()); }
  /// A server named by address (UDP).
  void add(const link::Address& address) { servers_.emplace_back().address = address; }
  /// The index of the server at `from`; -1 if none.
  int find(const link::Address& from) const noexcept;

  /// Heard from (at `heard_ns`, 0: never) within the server timeout of `now`.
  bool heard_within(std::int64_t heard_ns, std::int64_t now) const noexcept {
    return heard_ns > 0 && now - heard_ns < timeout_ns_;
  }
  bool alive(const ServerEntry& s, std::int64_t now) const noexcept { return heard_within(s.heard_ns, now); }
  std::uint64_t count_alive(std::int64_t now) const noexcept;

  /// §9: a peer found on a bus, whose COOKIE checked under the session's key, becomes a server of
  /// this client, to be sent what the resend buffer holds (from `oldest_held`). Past kMaxServers, one
  /// gone quiet (and not `followed`) makes room, or the peer is not taken: -1.
  int discovered(const link::Address& from, int followed, std::uint64_t oldest_held, std::int64_t now);

  /// §6: the server to follow when `followed` went quiet (another alive and compatible one), or -1
  /// when none is needed or none can be.
  int fail_over(int followed, std::int64_t now) const noexcept;
  /// ClientOptions::follow_best: the alive, compatible server with the lowest quality figure, if it
  /// is at least 10% below the followed one's (or the followed one's is unknown), so that noise in
  /// the figures does not make the client move back and forth; -1 when the followed one stays.
  int best(int followed, std::int64_t now) const noexcept;

 private:
  std::int64_t timeout_ns_;
  std::vector<ServerEntry> servers_;
};

}  // namespace wirefit
