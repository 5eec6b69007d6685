#pragma once
/// @file
/// What a think server is told (wirefit-server's options, Server's
/// constructor): where it listens, its keys, limits, threads and intervals.
/// The server's parts read these and nothing of the Server facade.

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "wirefit/common/think_engine.hpp"
#include "wirefit/proto/auth.hpp"

namespace wirefit::server {

struct ServerOptions {
  /// Where it listens: an address or a comma-separated list of them (wirefit/link/url.hpp):
  /// HOST:PORT or udp://HOST:PORT (port 0 picks one), dds://DOMAIN/PARTITION, mem://NAME; empty: none.
  std::string listen = "127.0.0.1:7700";
  std::string dds;                         ///< Cyclone DDS DOMAIN/PARTITION (dds:// accepted; PROTOCOL.md §9); empty: none
  std::string bus;                         ///< an in-process bus (mem://NAME of a client in this process; tests); empty: none
  std::string http = "127.0.0.1:7780";     ///< HTTP HOST:PORT for /metrics and /status; empty: none
  /// A request from elsewhere than loopback sees /status's detail about peers (the clients heard:
  /// sender ids, addresses) only with `Authorization: Bearer <these 64 hex digits>`.
  std::optional<proto::Key> http_token;
  std::string data_dir;                    ///< persistence; empty keeps everything in memory
  int think_threads = 0;                   ///< 0: one less than the cores, at least one
  int think_batch = 20;                    ///< replays per session per pass (the fair share)
  /// Think exactly `thinks` replays per stored experience (the thesis's
  /// fixed thinks per action; for simulations), publishing as soon as that
  /// budget is met, instead of as fast as the cores allow.
  bool budgeted = false;
  /// Without `budgeted`: replays per stored experience at most (a real-time
  /// thinking budget). ThinkOptions::parameters_thinks (-2, the default) is
  /// the session's `thinks`, so real time thinks at most what lockstep does;
  /// ThinkOptions::unlimited (-1) thinks as fast as the cores allow.
  int think_cap = ThinkOptions::parameters_thinks;
  /// Without `budgeted`: replays per second per session at most (0: no such cap).
  double think_rate = 0.0;
  /// Scheduling of the think threads: `normal` (the default) for a
  /// dedicated think server or a lockstep simulation; `idle` (SCHED_IDLE)
  /// to think only on cycles nothing else on the machine wants.
  ThinkPriority think_priority = ThinkPriority::normal;
  std::chrono::milliseconds publish_interval{50};   ///< snapshots to every client of a session
  /// Snapshot bytes a session may publish a second on average (0: no cap). A
  /// publish goes whenever the session's bucket is not in debt and leaves it
  /// in debt by the snapshot's size, so a large network publishes less often,
  /// never never: the next interval tries again (counted, snapshots_deferred).
  /// Publishing, signing and sending run on the thread that receives every
  /// session's datagrams, so this bounds what one session's network size
  /// takes from the others. Unset: 4 MiB/s, and no cap when `budgeted`
  /// (a lockstep simulation, whose clients pace the publishes by waiting for
  /// each: a cap would only stretch their waits).
  std::optional<double> snapshot_rate;
  double snapshot_rate_in_use() const noexcept {
    return snapshot_rate.value_or(budgeted ? 0.0 : kDefaultSnapshotRate);
  }
  static constexpr double kDefaultSnapshotRate = 4.0 * (1 << 20);
  std::chrono::milliseconds heartbeat_interval{250};
  std::chrono::milliseconds persist_interval{200};  ///< snapshot file
  /// Group commit: how often the experiences logged since the last commit are written, fsynced and
  /// then acknowledged as durable (PROTOCOL.md §6). Bounds the acknowledgement delay.
  std::chrono::microseconds commit_interval{5000};
  std::chrono::milliseconds client_timeout{10000};  ///< silent clients stop receiving snapshots
  std::size_t max_sessions = 64;
  std::size_t max_clients_per_session = 256;
  std::uint32_t max_replay_capacity = 1000000;  ///< a session's replay buffer is capped here
  std::size_t queue_capacity = 65536;           ///< experiences waiting per session (drop-oldest)
  /// The queue's bound in bytes: wide experiences get fewer places.
  std::size_t queue_bytes = std::size_t{32} << 20;
  /// Memory a session may reserve at most: its replay buffer at full
  /// capacity, its queue, its log's write buffer and its network. A HELLO
  /// asking for more creates nothing (counted, `sessions_refused_memory`).
  std::size_t session_memory = std::size_t{1} << 30;
  /// Memory all sessions may reserve together; 0: half the memory this process may use (the
  /// machine's, or its control group's limit when lower: a container's, a unit's MemoryMax).
  std::size_t memory = 0;
  std::size_t chunk_bytes = 1400;               ///< snapshot bytes per SNAPSHOT_CHUNK
  std::size_t max_datagram = 65507;             ///< larger datagrams are refused as oversize
  /// An experience with a state, next-state or reward component beyond ±this is refused at ingest
  /// (out_of_limits, counted): a key holder's 1e308s would otherwise train every robot of the
  /// session on weights of 1e300. 0: no bound beyond finiteness.
  double max_magnitude = 1e6;
  /// Sender id; 0 picks a random one. It must change at every start: that is how clients notice a restart.
  std::uint32_t server_id = 0;
  /// Added to every session's learner seed (a population's servers train from different seeds;
  /// PROTOCOL.md §9). The session's HELLO is unchanged.
  std::uint64_t seed_offset = 0;
  /// The quality figure a server reports for a session's weights (PROTOCOL.md §4), lower is better:
  /// `fresh`, the RMS advantage-learning error of the newest 256 experiences, each scored before any
  /// training on it (out of sample); `replay`, the same error of the weights last published over the
  /// newest 256 stored experiences, which they were trained on (in sample). docs/RESULTS.md compares them.
  enum class Quality : std::uint8_t { fresh, replay };
  Quality quality = Quality::fresh;
  /// Population-based training (off when empty): the other servers of the population, as a client
  /// names them (udp://H:P[,...] or dds://D/P), and how often a lagging session takes the best one's
  /// weights (PROTOCOL.md §9).
  std::string pbt_peers;
  std::chrono::milliseconds pbt_interval{5000};
  /// PROTOCOL.md §8: the deployment's master key. Every session not in
  /// `session_keys` has the key derived from it (proto::session_key), so a
  /// robot given its session's key (wirefit-keygen --robot) can tag nothing
  /// of another session. Without it only the sessions in `session_keys` are
  /// served.
  std::optional<proto::Key> key;
  /// `key` is every session's key as it is, not a master (wirefit-server
  /// --shared-key): every robot that holds it can act as any session's robot.
  /// For a lab whose robots trust each other; logged at start.
  bool shared_key = false;
  std::map<std::uint32_t, proto::Key> session_keys;  ///< a session's own key
  /// PROTOCOL.md §8: the seed of the server's Ed25519 key (the signing key file). With it every
  /// snapshot sent carries the server's signature, for clients that pin its public key.
  std::optional<proto::Key> signing_seed;
  /// Datagrams a second one source (address and port) may send on average, in bursts of as
  /// many; beyond it they are dropped before anything else (`rate_limited`). 0: no limit.
  double rate_limit = 200000;
  /// No keys: untagged datagrams from anyone (a trusted lab network only;
  /// logged loudly and shown in /status). Without it a key is required.
  bool insecure = false;
  /// Whether datagrams of this session can be authentic: the server is
  /// insecure, or has a key for it.
  bool serves(std::uint32_t session) const noexcept {
    return insecure || key.has_value() || session_keys.contains(session);
  }
  /// The key datagrams of this session are tagged with; none when the
  /// server is insecure or serves no such session.
  std::optional<proto::Key> key_for(std::uint32_t session) const noexcept {
    if (insecure) return std::nullopt;
    if (const auto it = session_keys.find(session); it != session_keys.end()) return it->second;
    if (!key) return std::nullopt;
    return shared_key ? *key : proto::session_key(*key, session);
  }

  /// Empty when usable; otherwise what is wrong.
  std::string validate() const;
};

}  // namespace wirefit::server
