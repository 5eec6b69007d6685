#include "listener.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <optional>
#include <random>
#include <thread>
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it
#include <boost/asio.hpp>
#include <vector>

#include "prometheus.hpp"
#include "wirefit/link/link.hpp"
#include "wirefit/proto/endpoint.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit::server {

namespace asio = boost::asio;
using Clock = std::chrono::steady_clock;

namespace {

std::int64_t now_ns() { return Clock::now().time_since_epoch().count(); }

struct ClientEntry {
  link::Address endpoint;  // its link and address there
  std::uint32_t sender = 0;
  std::int64_t heard_ns = 0;
  std::uint64_t next_sequence = 0;
  std::uint64_t datagrams = 0;
  std::uint64_t numbered = 0;         // one past the highest of this client's experience numbers received
  std::uint64_t acked = 0;            // of those, how many acked_snapshot was trained on (client numbering)
  std::uint64_t acked_snapshot = 0;
  std::uint64_t durable_sent = 0;     // the durable mark last told to this client
  proto::ReplayWindow window;         // its sequence numbers seen (PROTOCOL.md §8)
  // PROTOCOL.md §8, the restart handshake: with a pinning client of a signing server, the key its
  // chunks and heartbeats are tagged with, known only to this instance and that client.
  std::optional<proto::Key> pair_key;
  proto::Key pair_of{};  // the client's exchange key `pair_key` was derived from
  std::uint64_t applied = 0;   // the snapshot id its HEARTBEAT says it acts on
  int stalled_rounds = 0;      // heartbeat rounds since `applied` last changed while it is not our newest
};

/// A client heard lately, as /status lists it.
struct HeardClient {
  std::uint32_t sender = 0;
  std::string via;
  double seconds_ago = 0;
};

/// This transport's view of one session, readable from the HTTP thread.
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

}  // namespace

class Listener::Impl {
 public:
  Impl(const ServerOptions& o, Core& core)
      : options_(o), core_(core), publish_timer_(io_), heartbeat_timer_(io_) {
    while (id_ == 0) id_ = o.server_id != 0 ? o.server_id : std::random_device{}();
    if (o.signing_seed) signing_ = proto::signing_key_from_seed(*o.signing_seed);
    // Checked by ServerOptions::validate.
    if (!o.listen.empty()) {
      proto::Endpoint e;
      proto::parse_udp_address(o.listen, e);
      try {
        carriers_.push_back(link::make_udp_link(io_, e.host, e.port, 1 << 23));
      } catch (const std::runtime_error& error) {
        throw std::runtime_error(std::string("--listen: ") + error.what());
      }
      port_ = carriers_.back()->port();
    }
    if (!o.dds.empty()) {
      carriers_.push_back(link::make_dds_link(io_, o.dds.rfind("dds://", 0) == 0 ? o.dds : "dds://" + o.dds));
    }
    if (!o.bus.empty()) carriers_.push_back(link::make_memory_link(io_, o.bus));
  }

  ~Impl() {
    stop();
    for (auto& l : carriers_) l->stop();
  }

  void start() {
    for (std::size_t i = 0; i < carriers_.size(); ++i) {
      carriers_[i]->start(
          static_cast<std::uint8_t>(i),
          [this](std::span<const std::uint8_t> bytes, const link::Address& from, bool oversize) {
            from_ = from;
            if (oversize) return reject(proto::DecodeError::oversize);
            handle(bytes);
          },
          [] {});
    }
    on_publish_timer({});
    on_heartbeat_timer({});
    thread_ = std::thread([this] { io_.run(); });
  }

  void stop() {
    if (!thread_.joinable()) return;
    asio::post(io_, [this] { io_.stop(); });
    thread_.join();
  }

  std::uint16_t port() const noexcept { return port_; }
  std::uint32_t id() const noexcept { return id_; }
  void ignore_sender(std::uint32_t sender) {
    std::lock_guard lock(ignored_mutex_);
    ignored_.push_back(sender);
  }
  bool ignored(std::uint32_t sender) const {
    std::lock_guard lock(ignored_mutex_);
    return std::find(ignored_.begin(), ignored_.end(), sender) != ignored_.end();
  }

  std::vector<std::string> links() const {
    std::vector<std::string> names;
    for (const auto& l : carriers_) names.push_back(l->name());
    return names;
  }

  // Delivery (I/O thread): the snapshot's chunks to every live client, then
  // the acknowledgement when it covers everything ingested.
  void deliver(std::uint32_t session, std::uint64_t snapshot_id, std::span<const std::uint8_t> snapshot,
               bool complete) {
    SessionLink& link = link_of(session);
    link.latest.assign(snapshot.begin(), snapshot.end());
    if (signing_) {
      // PROTOCOL.md §8: the snapshot, then the server's signature over it, chunked as one.
      const proto::Signature signature = proto::sign_snapshot(session, snapshot_id, snapshot, *signing_);
      link.latest.insert(link.latest.end(), signature.begin(), signature.end());
    }
    link.latest_id = snapshot_id;
    const auto chunks = proto::split_snapshot(link.latest, snapshot_id, options_.chunk_bytes);
    const std::int64_t now = now_ns();
    for (ClientEntry& c : link.clients) {
      if (now - c.heard_ns > timeout_ns()) continue;
      send_chunks(session, chunks, c);
      if (complete) {
        c.acked = c.numbered;
        c.acked_snapshot = snapshot_id;
        send_heartbeat(session, c);
      }
    }
  }

  void publish_soon(std::uint32_t session) {
    asio::post(io_, [this, session] { core_.publish(session, *owner_); });
  }

  // More of `session` is durable: tell each live client whose mark moved (PROTOCOL.md §6).
  void durable_soon(std::uint32_t session) {
    asio::post(io_, [this, session] {
      const std::int64_t now = now_ns();
      for (ClientEntry& c : link_of(session).clients) {
        if (now - c.heard_ns <= timeout_ns() && core_.durable(session, c.sender) != c.durable_sent) {
          send_heartbeat(session, c);
        }
      }
    });
  }

  // A session being made (Core::open said pending) is ready, or will not be: admit the clients
  // whose HELLOs waited for it, or forget them (I/O thread).
  void session_opened(std::uint32_t session, bool created) {
    asio::post(io_, [this, session, created] {
      const auto it = waiting_.find(session);
      if (it == waiting_.end()) return;
      const std::vector<WaitingHello> hellos = std::move(it->second);
      waiting_.erase(it);
      if (!created) return;
      for (const WaitingHello& w : hellos) admit_client(session, w.sender, w.sequence, w.from, w.hello);
    });
  }

  void set_owner(Delivery* owner) { owner_ = owner; }

  // The transport's counters of a session, in /metrics and in the session's /status object alike
  // (the core's are its metrics table's).
  struct SessionRow {
    const char* key;
    const char* metric;
    const char* type;
    const char* help;
    std::atomic<std::uint64_t> SessionLink::*field;
  };
  static constexpr SessionRow kSessionRows[] = {
      {"clients", "wirefit_session_clients", "gauge", "clients known", &SessionLink::client_count},
      {"datagrams", "wirefit_session_datagrams_total", "counter", "experience datagrams accepted",
       &SessionLink::datagrams},
      {"datagrams_lost", "wirefit_session_datagrams_lost_total", "counter",
       "datagrams missing from the clients' sequences", &SessionLink::lost},
      {"datagrams_reordered", "wirefit_session_datagrams_reordered_total", "counter",
       "datagrams that arrived after a later one of the same client", &SessionLink::reordered},
  };

  void write_metrics(std::ostream& m) const {
    using prometheus::family;
    family(m, "wirefit_datagrams_received_total", "counter", "UDP datagrams received");
    m << "wirefit_datagrams_received_total " << received_.load() << '\n';
    family(m, "wirefit_datagrams_rejected_total", "counter", "datagrams dropped, by reason (PROTOCOL.md)");
    for (int i = 1; i < proto::decode_error_count; ++i) {
      m << "wirefit_datagrams_rejected_total{reason=\"" << proto::to_string(static_cast<proto::DecodeError>(i))
        << "\"} " << rejected_[static_cast<std::size_t>(i)].load() << '\n';
    }
    family(m, "wirefit_datagrams_sent_total", "counter", "datagrams sent");
    m << "wirefit_datagrams_sent_total " << sent_.load() << '\n';
    family(m, "wirefit_send_errors_total", "counter", "datagrams the socket refused");
    m << "wirefit_send_errors_total " << send_errors_.load() << '\n';
    family(m, "wirefit_datagrams_unexpected_total", "counter", "valid datagrams of a type servers do not take");
    m << "wirefit_datagrams_unexpected_total " << unexpected_.load() << '\n';
    family(m, "wirefit_sessions_refused_total", "counter", "sessions not created (limit reached or failure)");
    m << "wirefit_sessions_refused_total " << sessions_refused_.load() << '\n';
    std::lock_guard lock(links_mutex_);
    std::vector<std::pair<std::uint32_t, const SessionLink*>> links;
    for (const auto& [id, link] : links_) links.emplace_back(id, link.get());
    const auto id = [&](std::size_t i) { return links[i].first; };
    for (const SessionRow& r : kSessionRows) {
      prometheus::per_session(m, r.metric, r.type, r.help, links.size(), id,
                              [&](std::size_t i) { return ((*links[i].second).*r.field).load(); });
    }
  }

  nlohmann::json status() const {
    nlohmann::json rejected = nlohmann::json::object();
    for (int i = 1; i < proto::decode_error_count; ++i) {
      rejected[std::string(proto::to_string(static_cast<proto::DecodeError>(i)))] =
          rejected_[static_cast<std::size_t>(i)].load();
    }
    std::uint64_t dropped = 0;
    for (const auto& l : carriers_) dropped += l->dropped();
    return {{"server_id", id_}, {"udp_port", port_}, {"links", links()}, {"link_dropped", dropped},
            {"authentication", options_.insecure ? "off" : "keyed"},
            {"snapshots_signed", signing_.has_value()}, {"cookies_sent", cookies_sent_.load()},
            {"datagrams_received", received_.load()},
            {"datagrams_rejected", rejected}, {"datagrams_unexpected", unexpected_.load()},
            {"experiences_received", experiences_.load()}};
  }

  void decorate(nlohmann::json& sessions) const {
    std::lock_guard lock(links_mutex_);
    for (auto& s : sessions) {
      const auto it = links_.find(s["session"].get<std::uint32_t>());
      const bool known = it != links_.end();
      for (const SessionRow& r : kSessionRows) s[r.key] = known ? ((*it->second).*r.field).load() : 0;
      // The clients heard within the client timeout, as of the last heartbeat round.
      nlohmann::json heard = nlohmann::json::array();
      if (known) {
        std::lock_guard heard_lock(it->second->heard_mutex);
        for (const HeardClient& c : it->second->heard) {
          heard.push_back({{"sender", c.sender}, {"via", c.via}, {"heard_seconds_ago", c.seconds_ago}});
        }
      }
      s["clients_heard"] = std::move(heard);
    }
  }

 private:
  SessionLink& link_of(std::uint32_t session) {
    std::lock_guard lock(links_mutex_);
    auto& link = links_[session];
    if (!link) link = std::make_unique<SessionLink>();
    return *link;
  }

  std::int64_t timeout_ns() const {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(options_.client_timeout).count();
  }


  void reject(proto::DecodeError e) { rejected_[static_cast<std::size_t>(e)].fetch_add(1, std::memory_order_relaxed); }

  // The entry of this sender at this address, if it has one.
  ClientEntry* find_client(SessionLink& link, std::uint32_t sender, const link::Address& from) {
    for (ClientEntry& c : link.clients) {
      if (c.sender == sender && c.endpoint == from) return &c;
    }
    return nullptr;
  }

  // This transport's view of a session it knows; nullptr (and nothing made) otherwise.
  SessionLink* find_link(std::uint32_t session) {
    std::lock_guard lock(links_mutex_);
    const auto it = links_.find(session);
    return it == links_.end() ? nullptr : it->second.get();
  }

  // A client admitted by its HELLO (same sender id, same address); nullptr otherwise.
  ClientEntry* admitted(std::uint32_t session, std::uint32_t sender) {
    SessionLink* link = find_link(session);
    return link == nullptr ? nullptr : find_client(*link, sender, from_);
  }

  // Admission at a HELLO: the client's entry, made if need be.
  ClientEntry* client_of(SessionLink& link, std::uint32_t sender, const link::Address& from) {
    if (ClientEntry* c = find_client(link, sender, from)) return c;
    if (link.clients.size() >= options_.max_clients_per_session) {
      // Replace the client heard from least recently if it has gone quiet.
      auto oldest = std::min_element(link.clients.begin(), link.clients.end(),
                                     [](const auto& a, const auto& b) { return a.heard_ns < b.heard_ns; });
      if (now_ns() - oldest->heard_ns < timeout_ns()) return nullptr;
      *oldest = ClientEntry{};
      oldest->endpoint = from;
      oldest->sender = sender;
      return &*oldest;
    }
    ClientEntry& added = link.clients.emplace_back();
    added.endpoint = from;
    added.sender = sender;
    link.client_count.store(link.clients.size());
    return &link.clients.back();
  }

  // A valid datagram from a client: liveness, and sequence gaps (over all of
  // its datagrams) estimate the datagrams lost on the way.
  static void heard(SessionLink& link, ClientEntry& c, std::uint64_t sequence) {
    c.heard_ns = now_ns();
    if (c.datagrams > 0 && sequence > c.next_sequence) {
      link.lost.fetch_add(sequence - c.next_sequence, std::memory_order_relaxed);
    } else if (c.datagrams > 0 && sequence < c.next_sequence) {
      link.reordered.fetch_add(1, std::memory_order_relaxed);
    }
    c.next_sequence = std::max(c.next_sequence, sequence + 1);
    ++c.datagrams;
  }

  // A client HELLO for a session that exists (PROTOCOL.md §4): the client is admitted (an entry in
  // the session's table) and answered.
  void admit_client(std::uint32_t session, std::uint32_t sender, std::uint64_t sequence, const link::Address& from,
                    const proto::Hello& hello) {
    // PROTOCOL.md §8: a client that pins this server's key sends an exchange key; from then on
    // what this instance sends it is tagged with the key the two derive, which no other holder
    // of the session key has.
    // A client repeats its HELLO every few hundred milliseconds with the same exchange key: the key
    // derived at its first is kept.
    SessionLink& link = link_of(session);
    std::optional<proto::Key> pair_key;
    const bool pairs = signing_ && !options_.insecure && hello.exchange_key != proto::Key{};
    if (pairs) {
      const ClientEntry* known = find_client(link, sender, from);
      if (known != nullptr && known->pair_key && known->pair_of == hello.exchange_key) {
        pair_key = known->pair_key;
      } else if (!(pair_key = proto::server_pair_key(exchange_, hello.exchange_key))) {
        return reject(proto::DecodeError::malformed);
      }
    }
    const bool first = find_client(link, sender, from) == nullptr;
    ClientEntry* c = client_of(link, sender, from);
    if (c == nullptr) return reject(proto::DecodeError::unknown_session);
    c->window.accept(sequence);
    c->pair_key = pair_key;
    c->pair_of = hello.exchange_key;
    heard(link, *c, sequence);
    proto::Hello answer;
    core_.answer(session, answer);
    if (pairs) answer.exchange_key = exchange_.public_key;
    answer.challenge = hello.challenge;
    proto::encode_hello(answer, payload_);
    if (signing_) {
      const proto::Signature signature = proto::sign_hello(
          session, id_, sender, std::span(payload_).first(proto::kHelloSignedSize), *signing_);
      std::copy(signature.begin(), signature.end(), payload_.begin() + proto::kHelloSignedSize);
    }
    send_to(session, proto::MessageType::hello, payload_, c->endpoint);
    // A client that joins late has the newest weights at once (§9), not at the next change.
    if (first && !link.latest.empty()) {
      send_chunks(session, proto::split_snapshot(link.latest, link.latest_id, options_.chunk_bytes), *c);
    }
  }

  void send_chunks(std::uint32_t session, const std::vector<proto::SnapshotChunk>& chunks, ClientEntry& c) {
    for (const auto& chunk : chunks) {
      proto::encode_snapshot_chunk(chunk, payload_);
      send_to(session, proto::MessageType::snapshot_chunk, payload_, c.endpoint, c.pair_key);
    }
  }

  void handle(std::span<const std::uint8_t> bytes) {
    received_.fetch_add(1, std::memory_order_relaxed);
    if (!limiter_.allow(source_bytes(), now_ns())) return reject(proto::DecodeError::rate_limited);
    proto::DatagramView d;
    if (const auto e = proto::decode_datagram(bytes, d, options_.max_datagram); e != proto::DecodeError::ok) {
      return reject(e);
    }
    const std::uint32_t session = d.header.session;
    // PROTOCOL.md §8: nothing is read, created or answered before the tag is checked. A keyed
    // server has no key for a session it does not serve: nothing of it is authentic.
    const proto::Key* key = options_.key_for(session);
    if (!options_.insecure && key == nullptr) return reject(proto::DecodeError::bad_tag);
    if (const auto e = proto::authenticate(d, key); e != proto::DecodeError::ok) return reject(e);
    if (ignored(d.header.sender)) return;  // this server's own client (Population)
    switch (d.header.type) {
      case proto::MessageType::hello: {
        proto::Hello hello;
        if (const auto e = proto::decode_hello(d.payload, hello); e != proto::DecodeError::ok) return reject(e);
        if (hello.role != 0) return reject(proto::DecodeError::malformed);
        // A HELLO seen before, from whatever address (a replay sent with a spoofed source), is refused.
        if (SessionLink* known = find_link(session)) {
          for (const ClientEntry& e : known->clients) {
            if (e.sender == d.header.sender && !e.window.fresh(d.header.sequence)) {
              return reject(proto::DecodeError::replayed);
            }
          }
        }
        // PROTOCOL.md §8: nothing is created or sent beyond a 16-byte cookie until the sender
        // shows it receives at its address (a stateless cookie, as WireGuard's cookie reply).
        if (!cookie_valid(hello.cookie, session, d.header.sender)) {
          const proto::Cookie cookie = cookie_for(cookie_secrets_[0], session, d.header.sender);
          cookies_sent_.fetch_add(1, std::memory_order_relaxed);
          return send_to(session, proto::MessageType::cookie, cookie, from_);
        }
        switch (core_.open(session, hello)) {
          case Core::Open::known:
          case Core::Open::created: break;
          case Core::Open::pending: {
            // Being made on the core's creation thread: answered when it is (session_opened).
            std::vector<WaitingHello>& waiting = waiting_[session];
            const auto same = std::find_if(waiting.begin(), waiting.end(),
                                           [&](const WaitingHello& w) { return w.sender == d.header.sender; });
            if (same != waiting.end()) {
              *same = {d.header.sender, d.header.sequence, from_, hello};
            } else if (waiting.size() < options_.max_clients_per_session) {
              waiting.push_back({d.header.sender, d.header.sequence, from_, hello});
            }
            return;
          }
          case Core::Open::wrong_shape: return reject(proto::DecodeError::wrong_shape);
          case Core::Open::full:
          case Core::Open::over_budget:
          case Core::Open::failed:
            sessions_refused_.fetch_add(1, std::memory_order_relaxed);
            return reject(proto::DecodeError::unknown_session);
        }
        return admit_client(session, d.header.sender, d.header.sequence, from_, hello);
      }
      case proto::MessageType::experience_batch: {
        proto::ExperienceBatchView batch;
        if (const auto e = batch.decode(d.payload); e != proto::DecodeError::ok) return reject(e);
        // HELLO before anything: a sender the session has not admitted creates no state.
        ClientEntry* c = admitted(session, d.header.sender);
        if (c == nullptr) {
          return reject(core_.known(session) ? proto::DecodeError::not_admitted : proto::DecodeError::unknown_session);
        }
        if (!c->window.accept(d.header.sequence)) return reject(proto::DecodeError::replayed);
        std::uint64_t accepted = 0;
        if (const auto e = core_.ingest(session, d.header.sender, batch, accepted); e != proto::DecodeError::ok) {
          return reject(e);
        }
        SessionLink& link = link_of(session);
        heard(link, *c, d.header.sequence);
        c->numbered = std::max(c->numbered, batch.first() + batch.count());
        link.datagrams.fetch_add(1, std::memory_order_relaxed);
        experiences_.fetch_add(batch.count(), std::memory_order_relaxed);
        return;
      }
      case proto::MessageType::heartbeat: {
        proto::Heartbeat hb;
        if (const auto e = proto::decode_heartbeat(d.payload, hb); e != proto::DecodeError::ok) return reject(e);
        if (!core_.known(session)) return reject(proto::DecodeError::unknown_session);
        ClientEntry* c = admitted(session, d.header.sender);
        if (c == nullptr) return reject(proto::DecodeError::not_admitted);
        if (!c->window.accept(d.header.sequence)) return reject(proto::DecodeError::replayed);
        heard(link_of(session), *c, d.header.sequence);
        core_.forget_below(session, d.header.sender, hb.durable);  // a client's lowest number it still holds
        if (hb.snapshot_id != c->applied) {
          c->applied = hb.snapshot_id;
          c->stalled_rounds = 0;
        }
        return;
      }
      case proto::MessageType::snapshot_chunk:
      case proto::MessageType::cookie:
        unexpected_.fetch_add(1, std::memory_order_relaxed);  // servers take neither snapshots nor cookies
        return;
    }
  }

  // Tagged with the session's key, or with a client's pairwise key when it has one (PROTOCOL.md §8).
  void send_to(std::uint32_t session, proto::MessageType type, std::span<const std::uint8_t> payload,
               const link::Address& to, const std::optional<proto::Key>& pair_key = std::nullopt) {
    proto::encode_message(type, session, id_, sequence_++, payload, datagram_,
                          pair_key ? &*pair_key : options_.key_for(session));
    if (!carriers_[to.link]->send(datagram_, to)) {
      send_errors_.fetch_add(1, std::memory_order_relaxed);
    } else {
      sent_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  // PROTOCOL.md §4: to a client, a HEARTBEAT acknowledges how many of its
  // experiences the snapshot `snapshot_id` was trained on.
  void send_heartbeat(std::uint32_t session, ClientEntry& c) {
    c.durable_sent = core_.durable(session, c.sender);
    const proto::Heartbeat hb{static_cast<std::uint64_t>(now_ns()), c.acked, c.acked_snapshot, c.durable_sent,
                              core_.quality(session)};
    proto::encode_heartbeat(hb, payload_);
    send_to(session, proto::MessageType::heartbeat, payload_, c.endpoint, c.pair_key);
  }

  void on_publish_timer(const boost::system::error_code& ec) {
    if (ec) return;
    core_.publish_all(*owner_);
    publish_timer_.expires_after(options_.publish_interval);
    publish_timer_.async_wait([this](const boost::system::error_code& e) { on_publish_timer(e); });
  }

  // The sender's link, then its address there (an IP address, 16 bytes with IPv4 in the first 4,
  // and port, little-endian; a bus peer's id).
  std::array<std::uint8_t, 19> source_bytes() const {
    std::array<std::uint8_t, 19> out{};
    out[0] = from_.link;
    std::copy(from_.bytes.begin(), from_.bytes.end(), out.begin() + 1);
    return out;
  }

  // A cookie binds the sender's address, its id and the session under a secret of this
  // instance; secrets change every two minutes and the previous one is still taken.
  proto::Cookie cookie_for(const proto::Key& secret, std::uint32_t session, std::uint32_t sender) const {
    std::array<std::uint8_t, 19 + 4 + 4> in{};
    const auto source = source_bytes();
    std::copy(source.begin(), source.end(), in.begin());
    for (int i = 0; i < 4; ++i) {
      in[static_cast<std::size_t>(19 + i)] = static_cast<std::uint8_t>(session >> (8 * i));
      in[static_cast<std::size_t>(23 + i)] = static_cast<std::uint8_t>(sender >> (8 * i));
    }
    return proto::cookie_of(in, secret);
  }
  bool cookie_valid(const proto::Cookie& cookie, std::uint32_t session, std::uint32_t sender) const {
    return cookie == cookie_for(cookie_secrets_[0], session, sender) ||
           cookie == cookie_for(cookie_secrets_[1], session, sender);
  }

  void on_heartbeat_timer(const boost::system::error_code& ec) {
    if (ec) return;
    const std::int64_t now = now_ns();
    if (now - cookie_rotated_ns_ > std::int64_t{120'000'000'000}) {
      cookie_secrets_[1] = cookie_secrets_[0];
      cookie_secrets_[0] = proto::random_key();
      cookie_rotated_ns_ = now;
    }
    for (const std::uint32_t session : core_.sessions()) {
      SessionLink& link = link_of(session);
      std::vector<HeardClient> heard;
      for (ClientEntry& c : link.clients) {
        if (now - c.heard_ns > timeout_ns()) continue;
        // PROTOCOL.md §4: a client that follows us (it reports a non-zero id) but has acted on
        // another snapshot than our newest for two rounds came to follow us (a failover,
        // follow_best) after our last publish: it gets the newest again, so that a client waiting
        // for weights (lockstep) is not left waiting for a change its waiting holds back.
        if (!link.latest.empty() && c.applied != 0 && c.applied != link.latest_id && ++c.stalled_rounds >= 2) {
          send_chunks(session, proto::split_snapshot(link.latest, link.latest_id, options_.chunk_bytes), c);
          c.stalled_rounds = 0;
        }
        send_heartbeat(session, c);
        heard.push_back({c.sender, carriers_[c.endpoint.link]->describe(c.endpoint), 1e-9 * static_cast<double>(now - c.heard_ns)});
      }
      std::lock_guard heard_lock(link.heard_mutex);
      link.heard = std::move(heard);
    }
    heartbeat_timer_.expires_after(options_.heartbeat_interval);
    heartbeat_timer_.async_wait([this](const boost::system::error_code& e) { on_heartbeat_timer(e); });
  }

  ServerOptions options_;
  Core& core_;
  Delivery* owner_ = nullptr;
  std::uint32_t id_ = 0;
  std::uint16_t port_ = 0;
  asio::io_context io_;
  std::vector<std::unique_ptr<link::Link>> carriers_;  // UDP, DDS, bus: as many as configured
  asio::steady_timer publish_timer_, heartbeat_timer_;
  std::thread thread_;
  mutable std::mutex links_mutex_;  // guards the map (not the client lists, which are I/O-thread-only)
  std::map<std::uint32_t, std::unique_ptr<SessionLink>> links_;
  link::Address from_;  // of the datagram being handled
  mutable std::mutex ignored_mutex_;
  std::vector<std::uint32_t> ignored_;  // sender ids of this server's own clients
  std::vector<std::uint8_t> payload_, datagram_;
  std::optional<proto::SigningKey> signing_;
  proto::ExchangeKey exchange_ = proto::random_exchange_key();  // this instance's, for pairwise keys
  proto::SourceRateLimiter limiter_{options_.rate_limit, options_.rate_limit};
  std::array<proto::Key, 2> cookie_secrets_{proto::random_key(), proto::random_key()};  // current, previous
  std::int64_t cookie_rotated_ns_ = now_ns();
  // HELLOs for sessions being made, answered when they are (at most max_clients_per_session each).
  struct WaitingHello {
    std::uint32_t sender;
    std::uint64_t sequence;
    link::Address from;
    proto::Hello hello;
  };
  std::map<std::uint32_t, std::vector<WaitingHello>> waiting_;
  std::uint64_t sequence_ = proto::random_sequence_start();  // PROTOCOL.md §8: never a nonce twice
  std::atomic<std::uint64_t> received_{0}, experiences_{0}, sent_{0}, send_errors_{0}, unexpected_{0},
      sessions_refused_{0}, cookies_sent_{0};
  std::array<std::atomic<std::uint64_t>, proto::decode_error_count> rejected_{};
};

Listener::Listener(const ServerOptions& options, Core& core)
    : impl_(std::make_unique<Impl>(options, core)) {
  impl_->set_owner(this);
}
Listener::~Listener() { stop(); }
void Listener::start() { impl_->start(); }
void Listener::stop() { impl_->stop(); }
std::uint16_t Listener::port() const noexcept { return impl_->port(); }
std::uint32_t Listener::sender_id() const noexcept { return impl_->id(); }
std::vector<std::string> Listener::links() const { return impl_->links(); }
void Listener::ignore_sender(std::uint32_t sender) { impl_->ignore_sender(sender); }
void Listener::deliver(std::uint32_t session, std::uint64_t snapshot_id, std::span<const std::uint8_t> snapshot,
                          bool complete) {
  impl_->deliver(session, snapshot_id, snapshot, complete);
}
void Listener::publish_soon(std::uint32_t session) { impl_->publish_soon(session); }
void Listener::durable_soon(std::uint32_t session) { impl_->durable_soon(session); }
void Listener::session_opened(std::uint32_t session, bool created) { impl_->session_opened(session, created); }
void Listener::write_metrics(std::ostream& out) const { impl_->write_metrics(out); }
nlohmann::json Listener::status() const { return impl_->status(); }
void Listener::decorate(nlohmann::json& sessions) const { impl_->decorate(sessions); }

}  // namespace wirefit::server
