#pragma once
// The server's transport (PROTOCOL.md): one I/O thread that owns the links
// (a UDP socket, a DDS partition, an in-process bus: wirefit/link/link.hpp),
// decodes and checks every datagram, keeps each session's clients
// (client_table.hpp), feeds the core and delivers its snapshots and
// heartbeats. One thread for every link, so a session's experiences come
// from one thread whatever carries them.
//
// Its parts, one concern each: listener.cpp (the links, the dispatch of a
// datagram by type, experiences and heartbeats in, snapshots and heartbeats
// out), listener_hello.cpp (admission at a HELLO, §4 and §8),
// client_table.cpp (the clients of each session), cookies.cpp (§8's
// cookies), listener_status.cpp (its /metrics and /status rows).

#include <array>
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <span>
#include <string>
#include <thread>
#include <vector>
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>

#include "client_table.hpp"
#include "cookies.hpp"
#include "core.hpp"
#include "wirefit/link/link.hpp"
#include "wirefit/link/url.hpp"
#include "wirefit/proto/auth.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/proto/snapshot.hpp"
#include "wirefit/server/options.hpp"

namespace wirefit::server {

/// Every address `o` listens on: `listen`'s list, then `dds` and `bus` (wirefit/link/url.hpp).
/// Empty when they parse, otherwise why not, naming the option.
std::string listen_urls(const ServerOptions& o, std::vector<link::Url>& out);

class Listener final : public Delivery {
 public:
  /// Binds the socket and joins the DDS partition it is given. Throws
  /// std::runtime_error when it cannot.
  Listener(const ServerOptions& options, Core& core);
  ~Listener() override;

  void start();
  void stop();  // idempotent
  std::uint16_t port() const noexcept { return port_; }  ///< the UDP port; 0 without UDP
  std::uint32_t sender_id() const noexcept { return id_; }
  /// What it listens on: udp://HOST:PORT, dds://DOMAIN/PARTITION, mem://NAME.
  std::vector<std::string> links() const;
  /// Take nothing from this sender id from now on (this server's own clients: population-based
  /// training). Any thread.
  void ignore_sender(std::uint32_t sender);

  // Delivery (called on the I/O thread, or posted to it).
  void deliver(std::uint32_t session, std::uint64_t snapshot_id, std::span<const std::uint8_t> snapshot,
               bool complete, const ReceivedBelow& received_below) override;
  void publish_soon(std::uint32_t session) override;
  void durable_soon(std::uint32_t session) override;
  void session_opened(std::uint32_t session, bool created) override;
  /// Publish every session, as the publish timer does, on the I/O thread. Any thread.
  void publish_all_soon();

  void write_metrics(std::ostream& out) const;
  /// Transport-wide fields of /status.
  nlohmann::json status() const;
  /// Add this transport's per-session fields (clients, datagrams, losses) to the core's session objects.
  void decorate(nlohmann::json& sessions) const { clients_.decorate(sessions); }

 private:
  // A HELLO for a session being made, answered when it is (session_opened).
  struct WaitingHello {
    std::uint32_t sender;
    std::uint64_t sequence;
    link::Address from;
    proto::Hello hello;
  };

  // listener.cpp: a datagram from `from`, checked and dispatched by its type.
  void handle(std::span<const std::uint8_t> bytes, const link::Address& from);
  // `paired`: its tag checked under the client's pair key (PROTOCOL.md §8), not the session's.
  void on_batch(const proto::DatagramView& d, ClientTable::Admitted admitted, bool paired);
  void on_heartbeat(const proto::DatagramView& d, ClientTable::Admitted admitted, bool paired);
  bool fresh(ClientEntry& c, std::uint64_t sequence, bool paired);
  // listener_hello.cpp: admission (PROTOCOL.md §4, §8).
  void on_hello(const proto::DatagramView& d, const link::Address& from);
  void admit_client(std::uint32_t session, std::uint32_t sender, std::uint64_t sequence, const link::Address& from,
                    const proto::Hello& hello);

  void reject(proto::DecodeError e) { rejected_[static_cast<std::size_t>(e)].fetch_add(1, std::memory_order_relaxed); }
  bool ignored(std::uint32_t sender) const;
  void send_to(std::uint32_t session, proto::MessageType type, std::span<const std::uint8_t> payload,
               const link::Address& to, const std::optional<proto::PairKeys>& pair = std::nullopt);
  void send_chunks(std::uint32_t session, const std::vector<proto::SnapshotChunk>& chunks, ClientEntry& c);
  void send_heartbeat(std::uint32_t session, ClientEntry& c);
  void on_publish_timer(const boost::system::error_code& ec);
  void on_heartbeat_timer(const boost::system::error_code& ec);

  ServerOptions options_;
  Core& core_;
  std::uint32_t id_ = 0;
  std::uint16_t port_ = 0;
  boost::asio::io_context io_;
  std::vector<std::unique_ptr<link::Link>> carriers_;  // UDP, DDS, bus: as many as configured
  boost::asio::steady_timer publish_timer_, heartbeat_timer_;
  link::IoThread thread_{io_};
  ClientTable clients_;
  Cookies cookies_;
  mutable std::mutex ignored_mutex_;
  std::vector<std::uint32_t> ignored_;  // sender ids of this server's own clients
  std::vector<std::uint8_t> payload_, datagram_;
  std::vector<std::uint8_t> plain_ = std::vector<std::uint8_t>(proto::kMaxDatagram);  // opened payloads (§8)
  std::optional<proto::SigningKey> signing_;
  proto::ExchangeKey exchange_ = proto::random_exchange_key();  // this instance's, for pairwise keys
  proto::SourceRateLimiter limiter_;
  // HELLOs for sessions being made (at most max_clients_per_session each).
  std::map<std::uint32_t, std::vector<WaitingHello>> waiting_;
  std::uint64_t sequence_ = proto::random_sequence_start();  // PROTOCOL.md §8: never a nonce twice
  std::atomic<std::uint64_t> received_{0}, experiences_{0}, sent_{0}, send_errors_{0}, unexpected_{0},
      sessions_refused_{0}, cookies_sent_{0};
  std::uint64_t unpinned_admitted_ = 0;  // keyed clients admitted that pin no server key (I/O thread)
  std::array<std::atomic<std::uint64_t>, proto::decode_error_count> rejected_{};
};

}  // namespace wirefit::server
