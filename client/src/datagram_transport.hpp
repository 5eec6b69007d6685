#pragma once
/// @file
/// The client's transport (PROTOCOL.md), over any link (UDP, DDS, the
/// in-process bus): one I/O thread that batches queued experiences into
/// EXPERIENCE_BATCH datagrams for every server, announces the session with
/// HELLO and HEARTBEAT, and reassembles the SNAPSHOT_CHUNKs of the server it
/// follows. Over UDP the servers are the ones named; over a bus they are
/// found (§9): a HELLO to every peer, answered by each server's COOKIE.
///
/// Its parts, one concern each: datagram_transport.cpp (the thread, the
/// counters, experiences out and the servers followed), client_handshake.cpp
/// (HELLOs, announcements, cookies and the restart handshake of §8),
/// datagram_receive.cpp (a server's datagram, checked and dispatched by
/// type), resend_ring.cpp (the resend buffer of §6), server_set.cpp (the
/// servers and which one to follow). Private to the client library.

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <thread>
#include <vector>
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>

#include "resend_ring.hpp"
#include "server_set.hpp"
#include "transport.hpp"
#include "wirefit/common/clock.hpp"
#include "wirefit/link/link.hpp"
#include "wirefit/proto/auth.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/proto/snapshot_assembler.hpp"

namespace wirefit {

class DatagramTransport final : public Transport {
 public:
  DatagramTransport(const ClientOptions& o, std::uint32_t id, const std::vector<link::Url>& servers);
  ~DatagramTransport() override;

  void start(TransportHost& host) override;
  void stop() override;
  void flush() override;
  void fill(ClientStats& s) const noexcept override;

 private:
  const proto::Key* key() const noexcept { return options_.key ? &*options_.key : nullptr; }
  // A keyed client that pins its server's public key takes weights only from an instance that proved
  // itself in the restart handshake (PROTOCOL.md §8).
  bool pinned() const noexcept { return options_.server_public_key.has_value() && key() != nullptr; }
  void reject(proto::DecodeError e) noexcept {
    rejected_[static_cast<std::size_t>(e)].fetch_add(1, std::memory_order_relaxed);
  }

  // datagram_transport.cpp: experiences out (PROTOCOL.md §4, §7), and the servers followed.
  void send_to(const link::Address& to);
  void send_batches();
  void rewind_stalled();
  void update_durable();
  void on_flush_timer(const boost::system::error_code& ec);
  void fail_over();
  void follow_best();
  void follow(int index);
  void count_servers();
  proto::SnapshotAssembler exact_assembler() const;

  // client_handshake.cpp: HELLOs, announcements and cookies (§4, §8, §9).
  void send_hello(const ServerEntry& server);
  void announce();
  void joined();
  void on_burst_timer(const boost::system::error_code& ec);
  void on_hello_timer(const boost::system::error_code& ec);
  void take_cookie(ServerEntry& server, const proto::CookieAnswer& answer);
  /// `hello` is `d`'s payload, decoded.
  bool verify_hello(const ServerEntry& server, const proto::DatagramView& d, bool from_current,
                    const proto::Hello& hello, std::optional<proto::PairKeys>& pair);
  /// What this client's datagrams to `server` are tagged with: the session's key, or the key it
  /// shares with the verified instance (PROTOCOL.md §8).
  const proto::Key* key_for(const ServerEntry& server) const noexcept {
    return server.pair ? &server.pair->transmit : key();
  }
  // A datagram from a server whose sender id changed: a restart, handled (§6, §8).
  void new_instance(int index, std::uint32_t sender, bool verified);

  // datagram_receive.cpp: a server's datagram, checked and dispatched by its type.
  void handle(std::span<const std::uint8_t> bytes, const link::Address& from);
  bool on_hello(int index, const proto::Hello& hello);
  bool on_heartbeat(int index, const proto::DatagramView& d);
  bool on_chunk(int index, const proto::DatagramView& d);

  ClientOptions options_;
  std::uint32_t id_;
  TransportHost* host_ = nullptr;
  std::size_t per_datagram_ = 1;
  static constexpr int kResendPerTick = 64;  // datagrams of resend per flush
  ResendRing ring_;
  std::uint64_t first_unsent_ = 0;  // experiences numbered below this were sent at least once
  ExperienceRecord record_;
  boost::asio::io_context io_;
  std::unique_ptr<link::Link> link_;
  boost::asio::steady_timer flush_timer_;
  boost::asio::steady_timer hello_timer_;
  boost::asio::steady_timer burst_timer_;  // announcements after a peer joined (joined())
  int burst_left_ = 0;
  std::chrono::milliseconds burst_delay_{5};
  link::IoThread thread_{io_};
  ServerSet servers_;
  int followed_ = -1;
  proto::SnapshotAssembler assembler_;
  proto::ExperienceBatchWriter writer_;
  std::vector<std::uint8_t> payload_, hello_payload_, datagram_;
  std::vector<std::uint8_t> plain_ = std::vector<std::uint8_t>(proto::kMaxDatagram);  // opened payloads (§8)
  proto::ExchangeKey exchange_ = proto::random_exchange_key();  // this client's, for pairwise keys (pinned)
  // §9: the challenge of this client's announcements over a bus, which a new server's COOKIE echoes.
  const proto::Challenge announce_challenge_ = proto::random_challenge();
  std::uint64_t sequence_ = proto::random_sequence_start();  // PROTOCOL.md §8: never a nonce twice
  std::atomic<std::uint64_t> abandoned_before_{0};
  std::atomic<std::uint64_t> resent_{0}, durable_all_{0}, overwritten_{0}, skipped_{0}, rewinds_{0};
  std::atomic<std::uint64_t> experiences_sent_{0}, datagrams_sent_{0}, send_errors_{0}, received_{0},
      ignored_{0}, chunks_{0}, completed_{0}, abandoned_{0}, switches_{0}, restarts_{0}, wrong_size_{0},
      bad_signature_{0}, cookies_{0}, hellos_bad_signature_{0};
  std::atomic<std::uint64_t> servers_known_{0}, servers_heard_{0};
  std::atomic<std::int64_t> followed_heard_ns_{0};
  std::atomic<int> followed_index_{-1};
  std::atomic<std::uint32_t> followed_id_{0};
  std::atomic<double> followed_quality_{std::numeric_limits<double>::quiet_NaN()};
  std::atomic<std::uint64_t> best_switches_{0};
  std::array<std::atomic<std::uint64_t>, proto::decode_error_count> rejected_{};
};

}  // namespace wirefit
