#pragma once
// The clients a server's transport knows, session by session (PROTOCOL.md §4): each admitted
// client's link and address, its sequence numbers and the acknowledgements it was sent, the
// newest snapshot for clients that join late, and the per-session counters of /metrics and
// /status. The client lists are the I/O thread's; the map and the counters are read from the
// HTTP thread.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "wirefit/common/clock.hpp"
#include "wirefit/link/link.hpp"
#include "wirefit/proto/auth.hpp"
#include "wirefit/proto/datagram.hpp"

namespace wirefit::server {

struct ClientEntry {
  link::Address endpoint;  // its link and address there
  std::uint32_t sender = 0;
  std::int64_t heard_ns = 0;
  std::uint64_t next_sequence = 0;
  std::uint64_t datagrams = 0;
  std::uint64_t acked = 0;            // acked_snapshot was trained on its experiences numbered below this
  std::uint64_t acked_snapshot = 0;
  std::uint64_t durable_sent = 0;     // the durable mark last told to this client
  proto::ReplayWindow window;         // its sequence numbers seen under the session key (PROTOCOL.md §8)
  // PROTOCOL.md §8, the restart handshake: with a pinning client of a signing server, the keys
  // known only to this instance and that client: what is sent to it (chunks, heartbeats) is tagged
  // with `pair->transmit`, its batches and heartbeats with `pair->receive`. Once one of those came
  // (`confirmed`), nothing of it under the session key is taken but HELLOs, and only such
  // datagrams move `pair_window`: no other holder of the session key can make the server refuse
  // this client's numbers.
  std::optional<proto::PairKeys> pair;
  proto::Key pair_of{};  // the client's exchange key `pair` was derived from
  bool confirmed = false;
  proto::ReplayWindow pair_window;
  std::uint64_t applied = 0;   // the snapshot id its HEARTBEAT says it acts on
  int stalled_rounds = 0;      // heartbeat rounds since `applied` last changed while it is not our newest
};

/// A client heard lately, as /status lists it.
struct HeardClient {
  std::uint32_t sender = 0;
  std::string via;
  double seconds_ago = 0;
};

/// The transport's view of one session, readable from the HTTP thread.
struct SessionLink {
  std::vector<ClientEntry> clients;  // I/O thread
  std::atomic<std::uint64_t> client_count{0}, datagrams{0}, lost{0}, reordered{0};
  // The newest snapshot delivered (signed if signing) and its id: a client admitted for the first
  // time gets it at once, without waiting for the weights to change (I/O thread).
  std::vector<std::uint8_t> latest;
  std::uint64_t latest_id = 0;
  mutable std::mutex heard_mutex;  // guards `heard`, refreshed by the I/O thread every heartbeat round
  std::vector<HeardClient> heard;
};

class ClientTable {
 public:
  ClientTable(std::size_t max_clients_per_session, std::chrono::nanoseconds client_timeout)
      : max_clients_(max_clients_per_session), timeout_ns_(client_timeout.count()) {}

  /// The session's view, made if need be.
  SessionLink& link_of(std::uint32_t session);
  /// The session's view if this transport knows it; nullptr (and nothing made) otherwise.
  SessionLink* find_link(std::uint32_t session);
  /// The entry of this sender at this address, if it has one.
  static ClientEntry* find(SessionLink& link, std::uint32_t sender, const link::Address& from);
  /// A client admitted by its HELLO (same sender id, same address), and its session's view; both
  /// null when there is none (nothing is made).
  struct Admitted {
    SessionLink* link = nullptr;
    ClientEntry* client = nullptr;
  };
  Admitted admitted(std::uint32_t session, std::uint32_t sender, const link::Address& from);
  /// Admission at a HELLO: the client's entry, made if need be; past `max_clients_per_session`,
  /// the entry of the client heard from least recently if it has gone quiet, else nullptr.
  ClientEntry* admit(SessionLink& link, std::uint32_t sender, const link::Address& from);
  /// Whether a live client other than the one at `from` has this sender id (PROTOCOL.md §8: an id
  /// is one client's until it goes quiet, so that no other peer can feed or move its numbering).
  bool taken_elsewhere(const SessionLink& link, std::uint32_t sender, const link::Address& from) const;
  /// A valid datagram from a client: liveness, and sequence gaps (over all of its datagrams)
  /// estimate the datagrams lost on the way.
  static void heard(SessionLink& link, ClientEntry& c, std::uint64_t sequence);
  /// Heard from within the client timeout of `now`.
  bool live(const ClientEntry& c, std::int64_t now) const { return now - c.heard_ns <= timeout_ns_; }

  /// The per-session rows of /metrics.
  void write_metrics(std::ostream& out) const;
  /// Each session object of /status gets the rows and the clients heard lately.
  void decorate(nlohmann::json& sessions) const;

 private:
  std::size_t max_clients_;
  std::int64_t timeout_ns_;
  mutable std::mutex mutex_;  // guards the map (not the client lists, which are I/O-thread-only)
  std::map<std::uint32_t, std::unique_ptr<SessionLink>> links_;
};

}  // namespace wirefit::server
