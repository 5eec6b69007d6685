// The client's transport (PROTOCOL.md), over any link (UDP, DDS, the
// in-process bus): one I/O thread that batches queued experiences into
// EXPERIENCE_BATCH datagrams for every server, announces the session with
// HELLO and HEARTBEAT, and reassembles the SNAPSHOT_CHUNKs of the server it
// follows. Over UDP the servers are the ones named; over a bus they are
// found (§9): a HELLO to every peer, answered by each server's COOKIE.

#include <algorithm>
#include <array>
#include <atomic>
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it
#include <boost/asio.hpp>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

#include "transport.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/link/link.hpp"
#include "wirefit/common/snapshot.hpp"
#include "wirefit/proto/endpoint.hpp"
#include "wirefit/proto/snapshot_assembler.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit {
namespace {

namespace asio = boost::asio;
using Clock = std::chrono::steady_clock;

std::int64_t now_ns() { return Clock::now().time_since_epoch().count(); }

class DatagramTransport final : public Transport {
 public:
  DatagramTransport(const ClientOptions& o, std::uint32_t id, TransportScheme scheme)
      : options_(o),
        id_(id),
        record_(o.state_size, o.action_size),
        flush_timer_(io_),
        hello_timer_(io_),
        burst_timer_(io_) {
    record_bytes_ = proto::experience_record_size(o.state_size, o.action_size);
    per_datagram_ = std::min<std::size_t>(
        0xffff, (o.max_datagram - proto::kOverhead - proto::kTagSize - proto::kBatchHeaderSize) / record_bytes_);
    ring_capacity_ = std::max(o.resend_capacity, per_datagram_);
    ring_.assign(ring_capacity_ * record_bytes_, 0);  // allocated once
    servers_.reserve(kMaxServers);
    switch (scheme) {
      case TransportScheme::udp:
        for (const std::string& url : o.servers) {
          link::Address address;
          if (const std::string problem = link::udp_address(url, address); !problem.empty()) {
            if (problem.rfind("cannot resolve", 0) == 0) throw std::runtime_error(problem);
            throw std::invalid_argument(problem);
          }
          servers_.emplace_back().address = address;
        }
        link_ = link::make_udp_link(io_, "0.0.0.0", 0, 1 << 21);
        break;
      case TransportScheme::dds:
      case TransportScheme::mem:
        if (o.servers.size() != 1) {
          throw std::invalid_argument("a client joins one " + std::string(scheme == TransportScheme::dds ? "dds" : "mem") +
                                      ":// partition, and finds its servers there");
        }
        link_ = scheme == TransportScheme::dds ? link::make_dds_link(io_, o.servers.front())
                                               : link::make_memory_link(io_, o.servers.front().substr(6));
        break;
    }
  }

  ~DatagramTransport() override {
    stop();
    link_->stop();
  }

  void start(TransportHost& host) override {
    host_ = &host;
    proto::Hello hello = host.hello();
    if (pinned()) hello.exchange_key = exchange_.public_key;  // PROTOCOL.md §8: the restart handshake
    proto::encode_hello(hello, payload_);
    hello_payload_ = payload_;
    link_->start(
        0, [this](std::span<const std::uint8_t> bytes, const link::Address& from, bool) { handle(bytes, from); },
        [this] { joined(); });
    on_hello_timer({});
    on_flush_timer({});
    thread_ = std::thread([this] { io_.run(); });
  }

  void stop() override {
    if (!thread_.joinable()) return;
    asio::post(io_, [this] {
      send_batches();
      io_.stop();
    });
    thread_.join();
  }

  void flush() override {
    asio::post(io_, [this] { send_batches(); });
  }

  void fill(ClientStats& s) const noexcept override {
    s.experiences_sent = experiences_sent_.load(std::memory_order_relaxed);
    s.experiences_resent = resent_.load(std::memory_order_relaxed);
    s.durable_acknowledged = durable_all_.load(std::memory_order_relaxed);
    s.unacknowledged = s.experiences_sent - std::min(s.experiences_sent, s.durable_acknowledged);
    s.unacknowledged_overwritten = overwritten_.load(std::memory_order_relaxed);
    s.resend_skipped = skipped_.load(std::memory_order_relaxed);
    s.resend_rewinds = rewinds_.load(std::memory_order_relaxed);
    s.datagrams_sent = datagrams_sent_.load(std::memory_order_relaxed);
    s.send_errors = send_errors_.load(std::memory_order_relaxed);
    s.datagrams_received = received_.load(std::memory_order_relaxed);
    for (std::size_t i = 0; i < s.received_rejected.size(); ++i) {
      s.received_rejected[i] = rejected_[i].load(std::memory_order_relaxed);
    }
    s.datagrams_ignored = ignored_.load(std::memory_order_relaxed);
    s.chunks_received = chunks_.load(std::memory_order_relaxed);
    s.snapshots_completed = completed_.load(std::memory_order_relaxed);
    s.snapshots_abandoned = abandoned_.load(std::memory_order_relaxed) + abandoned_before_.load(std::memory_order_relaxed);
    s.chunks_wrong_size = wrong_size_.load(std::memory_order_relaxed);
    s.snapshots_bad_signature = bad_signature_.load(std::memory_order_relaxed);
    s.hellos_bad_signature = hellos_bad_signature_.load(std::memory_order_relaxed);
    s.cookies_received = cookies_.load(std::memory_order_relaxed);
    s.server_switches = switches_.load(std::memory_order_relaxed);
    s.server_restarts = restarts_.load(std::memory_order_relaxed);
    s.servers_known = servers_known_.load(std::memory_order_relaxed);
    s.servers_heard = servers_heard_.load(std::memory_order_relaxed);
    s.followed_server = followed_index_.load(std::memory_order_relaxed);
    s.followed_server_id = followed_id_.load(std::memory_order_relaxed);
    s.followed_quality = followed_quality_.load(std::memory_order_relaxed);
    s.best_switches = best_switches_.load(std::memory_order_relaxed);
    s.server_alive = heard_within(followed_heard_ns_.load(std::memory_order_relaxed), now_ns());
  }

 private:
  struct Server {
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
    // PROTOCOL.md §8, the restart handshake (pinned clients): the challenge this client's HELLOs
    // carry (a new one each time an instance is verified) and the one before it; the key the
    // verified instance tags its datagrams to this client with.
    std::array<std::uint8_t, 16> challenge = proto::random_challenge(), previous_challenge{};
    std::optional<proto::Key> pair_key;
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

  const proto::Key* key() const noexcept { return options_.key ? &*options_.key : nullptr; }
  // A keyed client that pins its server's public key takes weights only from an instance that proved
  // itself in the restart handshake (PROTOCOL.md §8).
  bool pinned() const noexcept { return options_.server_public_key.has_value() && key() != nullptr; }

  // The lowest experience number still in the resend buffer.
  std::uint64_t oldest_held() const noexcept {
    return next_number_ > ring_capacity_ ? next_number_ - ring_capacity_ : 0;
  }

  // Go-back-N (PROTOCOL.md §6): a live server whose durable mark has not moved for a while although
  // it has been sent more is missing something (a datagram lost on the way): send again from its mark.
  void rewind_stalled() {
    const std::int64_t now = now_ns();
    const std::int64_t after = 2 * std::chrono::duration_cast<std::chrono::nanoseconds>(options_.hello_interval).count();
    for (Server& server : servers_) {
      if (!server.compatible || !alive(server, now) || server.durable >= server.cursor) continue;
      if (server.progress_ns == 0) server.progress_ns = now;  // first heard of: give it time
      if (now - server.progress_ns < after) continue;
      server.cursor = std::max(server.durable, oldest_held());
      server.progress_ns = now;
      rewinds_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  void send_to(const link::Address& to) {
    if (!link_->send(datagram_, to)) {
      send_errors_.fetch_add(1, std::memory_order_relaxed);
    } else {
      datagrams_sent_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  void send(proto::MessageType type, std::span<const std::uint8_t> payload) {
    proto::encode_message(type, options_.session, id_, sequence_++, payload, datagram_, key());
    for (const Server& server : servers_) send_to(server.address);
  }

  // The experiences numbered [from, to), all in the resend buffer, as records.
  void add_from_ring(std::uint64_t from, std::uint64_t to) {
    while (from < to) {
      const std::size_t slot = static_cast<std::size_t>(from % ring_capacity_);
      const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(to - from, ring_capacity_ - slot));
      writer_.add_encoded(std::span<const std::uint8_t>(ring_).subspan(slot * record_bytes_, n * record_bytes_),
                          static_cast<std::uint16_t>(n));
      from += n;
    }
  }

  // Number the queued experiences into the resend buffer, then send every server what it has not had
  // (PROTOCOL.md §6): new experiences to the servers that are caught up, in as few datagrams as fit,
  // one datagram for all of them; a server that restarted gets what it may have lost, from its last
  // durable mark on, at most `kResendPerTick` datagrams per call so that it is not flooded.
  void send_batches() {
    while (host_->next_experience(record_)) {
      const std::uint64_t number = next_number_++;
      if (number >= ring_capacity_) {
        const std::uint64_t gone = number - ring_capacity_;  // overwritten now
        for (Server& server : servers_) {
          if (server.cursor <= gone) {
            skipped_.fetch_add(gone + 1 - server.cursor, std::memory_order_relaxed);
            server.cursor = gone + 1;
          }
        }
        if (gone >= durable_all_.load(std::memory_order_relaxed)) overwritten_.fetch_add(1, std::memory_order_relaxed);
      }
      encoded_.clear();
      proto::append_experience_record(encoded_, static_cast<std::size_t>(options_.state_size),
                                      static_cast<std::size_t>(options_.action_size), record_.view());
      std::copy(encoded_.begin(), encoded_.end(),
                ring_.begin() + static_cast<std::ptrdiff_t>((number % ring_capacity_) * record_bytes_));
    }
    rewind_stalled();
    int resent_datagrams = 0;
    while (true) {
      // The servers furthest behind first; those at the same place share a datagram. Past the resend
      // limit, only what was never sent goes out.
      std::uint64_t from = next_number_;
      for (const Server& server : servers_) {
        if (server.cursor < first_unsent_ && resent_datagrams >= kResendPerTick) continue;
        from = std::min(from, server.cursor);
      }
      if (from == next_number_) break;
      const std::uint64_t to = std::min<std::uint64_t>(next_number_, from + per_datagram_);
      writer_.begin(payload_, static_cast<std::uint16_t>(options_.state_size),
                    static_cast<std::uint16_t>(options_.action_size), from);
      add_from_ring(from, to);
      proto::encode_message(proto::MessageType::experience_batch, options_.session, id_, sequence_++, payload_,
                            datagram_, key());
      for (Server& server : servers_) {
        if (server.cursor != from) continue;
        send_to(server.address);
        server.cursor = to;
      }
      if (from < first_unsent_) {
        resent_.fetch_add(std::min(to, first_unsent_) - from, std::memory_order_relaxed);
        ++resent_datagrams;
      }
      first_unsent_ = std::max(first_unsent_, to);
      experiences_sent_.store(first_unsent_, std::memory_order_relaxed);
    }
  }

  // The smallest durable mark over the servers: what may leave the resend buffer.
  void update_durable() {
    std::uint64_t all = next_number_;
    for (const Server& server : servers_) all = std::min(all, server.durable);
    // Monotone: a server found later has none of what the others acknowledged.
    durable_all_.store(std::max(all, durable_all_.load(std::memory_order_relaxed)), std::memory_order_relaxed);
  }

  void on_flush_timer(const boost::system::error_code& ec) {
    if (ec) return;
    send_batches();
    fail_over();
    count_servers();
    flush_timer_.expires_after(options_.flush_interval);
    flush_timer_.async_wait([this](const boost::system::error_code& e) { on_flush_timer(e); });
  }

  // HELLO to one server, echoing the cookie it gave this client (PROTOCOL.md §8; zeros: none yet).
  void send_hello(const Server& server) {
    std::copy(server.cookie.begin(), server.cookie.end(), hello_payload_.begin() + proto::kHelloCookieOffset);
    std::copy(server.challenge.begin(), server.challenge.end(), hello_payload_.begin() + proto::kHelloChallengeOffset);
    proto::encode_message(proto::MessageType::hello, options_.session, id_, sequence_++, hello_payload_, datagram_,
                          key());
    send_to(server.address);
  }

  // §9: over a bus, a HELLO without a cookie to every peer, which every server of the session
  // answers with a COOKIE; a server is taken once that COOKIE's tag checks. Sent with every HELLO
  // round, and at once when a new peer can hear this client.
  void announce() {
    if (!link_->discovers()) return;
    std::fill_n(hello_payload_.begin() + proto::kHelloCookieOffset, proto::Cookie{}.size(), std::uint8_t{0});
    proto::encode_message(proto::MessageType::hello, options_.session, id_, sequence_++, hello_payload_, datagram_,
                          key());
    send_to(link_->broadcast());
  }

  // A peer can now hear (or answer) this client, but may not yet take what it sends: DDS matches
  // the two ends of a pair one after the other. Announce at once and again after 5, 10, 20 and
  // 40 ms, so that a server found late answers within milliseconds, not at the next HELLO round.
  void joined() {
    announce();
    burst_left_ = 4;
    burst_delay_ = std::chrono::milliseconds(5);
    burst_timer_.expires_after(burst_delay_);
    burst_timer_.async_wait([this](const boost::system::error_code& e) { on_burst_timer(e); });
  }

  void on_burst_timer(const boost::system::error_code& ec) {
    if (ec || burst_left_ == 0) return;
    announce();
    if (--burst_left_ == 0) return;
    burst_delay_ *= 2;
    burst_timer_.expires_after(burst_delay_);
    burst_timer_.async_wait([this](const boost::system::error_code& e) { on_burst_timer(e); });
  }

  void on_hello_timer(const boost::system::error_code& ec) {
    if (ec) return;
    announce();
    for (const Server& server : servers_) send_hello(server);
    // PROTOCOL.md §4: the followed server hears the id of the snapshot acted on, the others 0.
    for (std::size_t i = 0; i < servers_.size(); ++i) {
      const proto::Heartbeat hb{static_cast<std::uint64_t>(now_ns()), experiences_sent_.load(),
                                static_cast<int>(i) == followed_ ? host_->applied_id() : 0, oldest_held()};
      proto::encode_heartbeat(hb, payload_);
      proto::encode_message(proto::MessageType::heartbeat, options_.session, id_, sequence_++, payload_, datagram_,
                            key());
      send_to(servers_[i].address);
    }
    if (options_.follow_best) follow_best();
    hello_timer_.expires_after(options_.hello_interval);
    hello_timer_.async_wait([this](const boost::system::error_code& e) { on_hello_timer(e); });
  }

  // Heard from (at `heard_ns`, 0: never) within the server timeout of `now`.
  bool heard_within(std::int64_t heard_ns, std::int64_t now) const {
    return heard_ns > 0 &&
           now - heard_ns < std::chrono::duration_cast<std::chrono::nanoseconds>(options_.server_timeout).count();
  }
  bool alive(const Server& s, std::int64_t now) const { return heard_within(s.heard_ns, now); }

  // §6 (several think servers): follow one server's weights; when it goes
  // quiet, follow another that is alive.
  void fail_over() {
    const std::int64_t now = now_ns();
    if (followed_ < 0 || alive(servers_[static_cast<std::size_t>(followed_)], now)) return;
    for (std::size_t i = 0; i < servers_.size(); ++i) {
      if (static_cast<int>(i) != followed_ && servers_[i].compatible && alive(servers_[i], now)) {
        follow(static_cast<int>(i));
        switches_.fetch_add(1, std::memory_order_relaxed);
        return;
      }
    }
  }

  // ClientOptions::follow_best: the alive, compatible server with the lowest quality figure, if it
  // is at least 10% below the followed one's (or the followed one's is unknown), so that noise in
  // the figures does not make the client move back and forth.
  void follow_best() {
    const std::int64_t now = now_ns();
    int best = -1;
    for (std::size_t i = 0; i < servers_.size(); ++i) {
      const Server& s = servers_[i];
      if (!s.compatible || !alive(s, now) || !std::isfinite(s.quality)) continue;
      if (best < 0 || s.quality < servers_[static_cast<std::size_t>(best)].quality) best = static_cast<int>(i);
    }
    if (best < 0 || best == followed_) return;
    const double current = followed_ >= 0 ? servers_[static_cast<std::size_t>(followed_)].quality
                                          : std::numeric_limits<double>::quiet_NaN();
    if (std::isfinite(current) && servers_[static_cast<std::size_t>(best)].quality > 0.9 * current) return;
    follow(best);
    best_switches_.fetch_add(1, std::memory_order_relaxed);
  }

  void follow(int index) {
    followed_ = index;
    followed_index_.store(index, std::memory_order_relaxed);
    abandoned_before_.fetch_add(assembler_.counters().abandoned, std::memory_order_relaxed);
    assembler_ = exact_assembler();  // ids of another server are not comparable
    abandoned_.store(0);
    followed_heard_ns_.store(servers_[static_cast<std::size_t>(index)].heard_ns);
    followed_id_.store(servers_[static_cast<std::size_t>(index)].sender, std::memory_order_relaxed);
    followed_quality_.store(servers_[static_cast<std::size_t>(index)].quality, std::memory_order_relaxed);
  }

  void count_servers() {
    const std::int64_t now = now_ns();
    servers_known_.store(servers_.size(), std::memory_order_relaxed);
    servers_heard_.store(static_cast<std::uint64_t>(std::count_if(
                             servers_.begin(), servers_.end(), [&](const Server& s) { return alive(s, now); })),
                         std::memory_order_relaxed);
  }

  // §9: a peer found on a bus, whose COOKIE checked under the session's key, becomes a
  // server of this client. At most kMaxServers: past that, one gone quiet (and not followed) makes
  // room, or the peer is ignored. -1 when it is not taken.
  int discovered(const link::Address& from) {
    const std::int64_t now = now_ns();
    std::size_t slot = servers_.size();
    if (slot == kMaxServers) {
      for (std::size_t i = 0; i < servers_.size(); ++i) {
        if (static_cast<int>(i) != followed_ && !alive(servers_[i], now)) slot = i;
      }
      if (slot == kMaxServers) return -1;
      servers_[slot] = Server{};
    } else {
      servers_.emplace_back();
    }
    Server& server = servers_[slot];
    server.address = from;
    // It may have missed what was sent before it was found: send it what the resend buffer holds.
    server.cursor = oldest_held();
    server.progress_ns = now;
    count_servers();
    return static_cast<int>(slot);
  }

  void reject(proto::DecodeError e) {
    rejected_[static_cast<std::size_t>(e)].fetch_add(1, std::memory_order_relaxed);
  }

  // A COOKIE (PROTOCOL.md §8) changes no server state but the cookie: it may come from a new
  // instance that has not proved itself yet. A new one is answered at once.
  void take_cookie(Server& server, const proto::DatagramView& d, bool from_current) {
    proto::Cookie cookie;
    if (const auto e = proto::decode_cookie(d.payload, cookie); e != proto::DecodeError::ok) return reject(e);
    if (from_current && !server.window.accept(d.header.sequence)) return reject(proto::DecodeError::replayed);
    cookies_.fetch_add(1, std::memory_order_relaxed);
    if (cookie != server.cookie) {  // a new one (first contact, a restart, a rotation)
      server.cookie = cookie;
      send_hello(server);
    }
  }

  // PROTOCOL.md §8, the restart handshake: a server HELLO counts only if the pinned key signed it
  // for this client and this session, over the challenge of this client's latest HELLO (or, from
  // the instance already verified, the one before) and with a usable exchange key, whose pairwise
  // key is `pair_key`. Counted otherwise.
  bool verify_hello(const Server& server, const proto::DatagramView& d, bool from_current, proto::Hello& hello,
                    std::optional<proto::Key>& pair_key) {
    if (const auto e = proto::decode_hello(d.payload, hello); e != proto::DecodeError::ok) {
      reject(e);
      return false;
    }
    const bool challenge_ok = hello.challenge == server.challenge ||
                              (from_current && hello.challenge == server.previous_challenge);
    if (!challenge_ok || hello.exchange_key == proto::Key{} ||
        !proto::hello_signature_valid(options_.session, d.header.sender, id_, d.payload.first(proto::kHelloSignedSize),
                                      hello.signature, *options_.server_public_key) ||
        !(pair_key = proto::client_pair_key(exchange_, hello.exchange_key))) {
      hellos_bad_signature_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    return true;
  }

  void handle(std::span<const std::uint8_t> bytes, const link::Address& from) {
    received_.fetch_add(1, std::memory_order_relaxed);
    proto::DatagramView d;
    if (const auto e = proto::decode_datagram(bytes, d); e != proto::DecodeError::ok) return reject(e);
    int index = -1;
    for (std::size_t i = 0; i < servers_.size(); ++i) {
      if (servers_[i].address == from) index = static_cast<int>(i);
    }
    if (d.header.session != options_.session) {
      ignored_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (index < 0) {
      // Only a server's first answer, a COOKIE under the session's key, makes a server known (§9):
      // the other clients of the partition send HELLOs too, and never COOKIEs.
      if (!link_->discovers() || d.header.type != proto::MessageType::cookie) {
        ignored_.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      if (const auto e = proto::authenticate(d, key()); e != proto::DecodeError::ok) return reject(e);
      if ((index = discovered(from)) < 0) {
        ignored_.fetch_add(1, std::memory_order_relaxed);
        return;
      }
    }
    Server& server = servers_[static_cast<std::size_t>(index)];
    const bool from_current = server.sender != 0 && d.header.sender == server.sender;
    // PROTOCOL.md §8: nothing is used before its tag is checked, nor twice. A pinned client takes
    // chunks and heartbeats only under the key it shares with the instance it verified.
    const proto::Key* tag_key = key();
    const bool paired_type = d.header.type != proto::MessageType::hello && d.header.type != proto::MessageType::cookie;
    if (pinned() && paired_type) {
      if (!from_current || !server.pair_key) return reject(proto::DecodeError::unauthenticated);
      tag_key = &*server.pair_key;
    }
    if (const auto e = proto::authenticate(d, tag_key); e != proto::DecodeError::ok) return reject(e);
    if (server.retired(d.header.sender)) return reject(proto::DecodeError::replayed);  // an old instance's
    if (d.header.type == proto::MessageType::cookie) return take_cookie(server, d, from_current);
    std::optional<proto::Key> verified_pair_key;  // set once a pinned client verified this HELLO
    if (pinned() && d.header.type == proto::MessageType::hello) {
      proto::Hello hello;
      if (!verify_hello(server, d, from_current, hello, verified_pair_key)) return;
    }
    if (server.sender != d.header.sender) {
      // A server picks a new sender id when it starts: this one restarted, and
      // its snapshot ids need not continue the old ones.
      if (server.sender != 0 && index == followed_) {
        follow(index);
        restarts_.fetch_add(1, std::memory_order_relaxed);
      }
      if (server.sender != 0) {
        // What the old instance had not made durable may be lost: send it again from its last
        // durable mark (the new instance skips what it kept, by our numbering).
        server.cursor = std::min(server.cursor, std::max(server.durable, oldest_held()));
        server.progress_ns = now_ns();
      }
      server.retire(server.sender);
      server.sender = d.header.sender;
      if (index == followed_) followed_id_.store(server.sender, std::memory_order_relaxed);
      server.window = {};
      if (verified_pair_key) {
        // A new instance proved itself: its answer to this challenge must not serve twice.
        server.previous_challenge = server.challenge;
        server.challenge = proto::random_challenge();
      }
    }
    if (verified_pair_key) server.pair_key = verified_pair_key;
    if (!server.window.accept(d.header.sequence)) return reject(proto::DecodeError::replayed);
    switch (d.header.type) {
      case proto::MessageType::hello: {
        proto::Hello hello;
        if (const auto e = proto::decode_hello(d.payload, hello); e != proto::DecodeError::ok) {
          return reject(e);
        }
        const proto::Hello& ours = host_->hello();
        server.compatible = proto::same_learner(hello, ours);  // the server may have capped the replay capacity
        if (!server.compatible) {
          reject(proto::DecodeError::wrong_shape);
          if (followed_ == index) {
            followed_ = -1;
            followed_index_.store(-1, std::memory_order_relaxed);
          }
          return;
        }
        break;
      }
      case proto::MessageType::heartbeat: {
        proto::Heartbeat hb;
        if (const auto e = proto::decode_heartbeat(d.payload, hb); e != proto::DecodeError::ok) {
          return reject(e);
        }
        if (index == followed_) host_->acknowledged(hb.experiences, hb.snapshot_id);
        server.quality = hb.quality;
        if (index == followed_) followed_quality_.store(hb.quality, std::memory_order_relaxed);
        if (hb.durable != server.durable) server.progress_ns = now_ns();
        server.durable = std::min(hb.durable, next_number_);
        update_durable();
        break;
      }
      case proto::MessageType::snapshot_chunk: {
        proto::SnapshotChunk chunk;
        if (const auto e = proto::decode_snapshot_chunk(d.payload, chunk); e != proto::DecodeError::ok) {
          return reject(e);
        }
        if (!server.compatible) {
          ignored_.fetch_add(1, std::memory_order_relaxed);
          return;
        }
        if (followed_ < 0) follow(index);
        if (index != followed_) {
          ignored_.fetch_add(1, std::memory_order_relaxed);
          break;
        }
        chunks_.fetch_add(1, std::memory_order_relaxed);
        switch (assembler_.add(chunk)) {
          case proto::SnapshotAssembler::Result::complete: {
            completed_.fetch_add(1, std::memory_order_relaxed);
            std::span<const std::uint8_t> whole = assembler_.bytes();
            if (options_.server_public_key) {
              // PROTOCOL.md §8: the snapshot, then the server's signature over it.
              const auto snapshot = whole.first(whole.size() - proto::kSignatureSize);
              if (!proto::snapshot_signature_valid(options_.session, assembler_.current_id(), snapshot,
                                                   whole.last(proto::kSignatureSize), *options_.server_public_key)) {
                bad_signature_.fetch_add(1, std::memory_order_relaxed);
                assembler_.refuse();  // a forged id must not make the server's next snapshots stale
                break;
              }
              whole = snapshot;
            }
            if (host_->offer_snapshot(whole) != SnapshotError::ok) assembler_.refuse();
            break;
          }
          case proto::SnapshotAssembler::Result::wrong_size:
            wrong_size_.fetch_add(1, std::memory_order_relaxed);
            break;
          default: break;
        }
        abandoned_.store(assembler_.counters().abandoned, std::memory_order_relaxed);
        break;
      }
      case proto::MessageType::experience_batch:
        ignored_.fetch_add(1, std::memory_order_relaxed);  // servers do not send experiences
        return;
      case proto::MessageType::cookie: return;  // taken above
    }
    server.heard_ns = now_ns();
    if (followed_ < 0 && server.compatible) follow(index);
    if (index == followed_) followed_heard_ns_.store(server.heard_ns, std::memory_order_relaxed);
  }

  ClientOptions options_;
  std::uint32_t id_;
  TransportHost* host_ = nullptr;
  std::size_t per_datagram_ = 1;
  static constexpr int kResendPerTick = 64;  // datagrams of resend per flush
  std::size_t record_bytes_ = 0, ring_capacity_ = 1;
  std::vector<std::uint8_t> ring_, encoded_;  // the resend buffer: experience number n at slot n % capacity
  std::uint64_t next_number_ = 0;             // experiences numbered so far (I/O thread)
  std::uint64_t first_unsent_ = 0;            // experiences numbered below this were sent at least once
  ExperienceRecord record_;
  static constexpr std::size_t kMaxServers = 16;  // servers a client finds on a bus and keeps
  asio::io_context io_;
  std::unique_ptr<link::Link> link_;
  asio::steady_timer flush_timer_;
  asio::steady_timer hello_timer_;
  asio::steady_timer burst_timer_;  // announcements after a peer joined (joined())
  int burst_left_ = 0;
  std::chrono::milliseconds burst_delay_{5};
  std::thread thread_;
  std::vector<Server> servers_;
  int followed_ = -1;
  /// Only snapshots of the size this client's network gives are assembled.
  proto::SnapshotAssembler exact_assembler() const {
    const NetworkShape shape = learner_shape(options_.state_size, options_.action_size, options_.parameters);
    return proto::SnapshotAssembler::exactly(encoded_snapshot_size(shape.parameter_count(), static_cast<std::size_t>(shape.inputs)) +
                                             (options_.server_public_key ? proto::kSignatureSize : 0));
  }
  proto::SnapshotAssembler assembler_ = exact_assembler();
  proto::ExperienceBatchWriter writer_;
  std::vector<std::uint8_t> payload_, hello_payload_, datagram_;
  proto::ExchangeKey exchange_ = proto::random_exchange_key();  // this client's, for pairwise keys (pinned)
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

}  // namespace

std::unique_ptr<Transport> make_datagram_transport(const ClientOptions& options, std::uint32_t client_id,
                                                   TransportScheme scheme) {
  return std::make_unique<DatagramTransport>(options, client_id, scheme);
}

}  // namespace wirefit
