#include "listener.hpp"

#include <algorithm>
#include <chrono>
#include <random>
#include <boost/asio.hpp>

namespace wirefit::server {

namespace asio = boost::asio;

std::string listen_urls(const ServerOptions& o, std::vector<link::Url>& out) {
  std::vector<link::Url> urls;
  if (!o.listen.empty()) {
    if (std::string p = link::parse_url_list(o.listen, urls, link::Scheme::udp); !p.empty()) return "--listen: " + p;
  }
  if (!o.dds.empty()) {
    link::Url url;
    if (std::string p = link::parse_url(o.dds, url, link::Scheme::dds); !p.empty()) return "--dds: " + p;
    if (url.scheme != link::Scheme::dds) return "--dds: '" + o.dds + "' is not DOMAIN/PARTITION or dds://DOMAIN/PARTITION";
    urls.push_back(std::move(url));
  }
  if (!o.bus.empty()) {
    link::Url url;
    url.scheme = link::Scheme::mem;
    url.bus = o.bus;
    urls.push_back(std::move(url));
  }
  out = std::move(urls);
  return {};
}

Listener::Listener(const ServerOptions& o, Core& core)
    : options_(o),
      core_(core),
      publish_timer_(io_),
      heartbeat_timer_(io_),
      clients_(o.max_clients_per_session, std::chrono::duration_cast<std::chrono::nanoseconds>(o.client_timeout)),
      limiter_(o.rate_limit, o.rate_limit) {
  while (id_ == 0) id_ = o.server_id != 0 ? o.server_id : std::random_device{}();
  if (o.signing_seed) signing_ = proto::signing_key_from_seed(*o.signing_seed);
  std::vector<link::Url> urls;
  if (const std::string problem = listen_urls(o, urls); !problem.empty()) throw std::invalid_argument(problem);
  for (const link::Url& url : urls) {
    try {
      carriers_.push_back(link::open_link(io_, url, true, 1 << 23));
    } catch (const std::runtime_error& error) {
      if (url.scheme != link::Scheme::udp) throw;
      throw std::runtime_error(std::string("--listen: ") + error.what());
    }
    if (url.scheme == link::Scheme::udp && port_ == 0) port_ = carriers_.back()->port();
  }
}

Listener::~Listener() {
  stop();
  for (auto& l : carriers_) l->stop();
}

void Listener::start() {
  for (std::size_t i = 0; i < carriers_.size(); ++i) {
    carriers_[i]->start(
        static_cast<std::uint8_t>(i),
        [this](std::span<const std::uint8_t> bytes, const link::Address& from, bool oversize) {
          if (oversize) return reject(proto::DecodeError::oversize);
          handle(bytes, from);
        },
        [] {});
  }
  on_publish_timer({});
  on_heartbeat_timer({});
  thread_.start();
}

void Listener::stop() { thread_.stop(); }

void Listener::ignore_sender(std::uint32_t sender) {
  std::lock_guard lock(ignored_mutex_);
  ignored_.push_back(sender);
}

bool Listener::ignored(std::uint32_t sender) const {
  std::lock_guard lock(ignored_mutex_);
  return std::find(ignored_.begin(), ignored_.end(), sender) != ignored_.end();
}

std::vector<std::string> Listener::links() const {
  std::vector<std::string> names;
  for (const auto& l : carriers_) names.push_back(l->name());
  return names;
}

// Delivery (I/O thread): the snapshot's chunks to every live client, then
// the acknowledgement when it covers everything ingested.
void Listener::deliver(std::uint32_t session, std::uint64_t snapshot_id, std::span<const std::uint8_t> snapshot,
                       bool complete, const ReceivedBelow& received_below) {
  SessionLink& link = clients_.link_of(session);
  link.latest.assign(snapshot.begin(), snapshot.end());
  if (signing_) {
    // PROTOCOL.md §8: the snapshot, then the server's signature over it, chunked as one.
    const proto::Signature signature = proto::sign_snapshot(session, snapshot_id, snapshot, *signing_);
    link.latest.insert(link.latest.end(), signature.begin(), signature.end());
  }
  link.latest_id = snapshot_id;
  const auto chunks = proto::split_snapshot(link.latest, snapshot_id, options_.chunk_bytes);
  const std::int64_t now = steady_ns();
  for (ClientEntry& c : link.clients) {
    if (!clients_.live(c, now)) continue;
    send_chunks(session, chunks, c);
    if (complete) {
      c.acked = received_below(c.sender);  // a prefix: nothing missing below it (§4)
      c.acked_snapshot = snapshot_id;
      send_heartbeat(session, c);
    }
  }
}

void Listener::publish_soon(std::uint32_t session) {
  asio::post(io_, [this, session] { core_.publish(session, *this); });
}

void Listener::publish_all_soon() {
  asio::post(io_, [this] { core_.publish_all(*this); });
}

// More of `session` is durable: tell each live client whose mark moved (PROTOCOL.md §6).
void Listener::durable_soon(std::uint32_t session) {
  asio::post(io_, [this, session] {
    const std::int64_t now = steady_ns();
    for (ClientEntry& c : clients_.link_of(session).clients) {
      if (clients_.live(c, now) && core_.durable(session, c.sender) != c.durable_sent) send_heartbeat(session, c);
    }
  });
}

void Listener::handle(std::span<const std::uint8_t> bytes, const link::Address& from) {
  received_.fetch_add(1, std::memory_order_relaxed);
  if (!limiter_.allow(source_bytes(from), steady_ns())) return reject(proto::DecodeError::rate_limited);
  proto::DatagramView d;
  if (const auto e = proto::decode_datagram(bytes, d, options_.max_datagram); e != proto::DecodeError::ok) {
    return reject(e);
  }
  // PROTOCOL.md §8: nothing is read, created or answered before the tag is checked and the
  // payload opened. A keyed server has no key for a session it does not serve: nothing of it is
  // authentic.
  if (!options_.serves(d.header.session)) return reject(proto::DecodeError::bad_tag);
  // A client paired with this instance tags its batches and heartbeats with the key the two
  // share; the header's session, sender and source say which client's key to check.
  const bool client_data = d.header.type == proto::MessageType::experience_batch ||
                           d.header.type == proto::MessageType::heartbeat;
  ClientTable::Admitted admitted;
  bool paired = false;
  if (client_data) {
    admitted = clients_.admitted(d.header.session, d.header.sender, from);
    if (admitted.client != nullptr && admitted.client->pair) {
      const proto::DecodeError e = proto::unseal(d, &admitted.client->pair->receive, plain_);
      paired = e == proto::DecodeError::ok;
      if (!paired && admitted.client->confirmed) return reject(e);
    }
  }
  if (!paired) {
    const std::optional<proto::Key> key = options_.key_for(d.header.session);  // the session's (derived) key
    if (const auto e = proto::unseal(d, key ? &*key : nullptr, plain_); e != proto::DecodeError::ok) return reject(e);
  }
  if (ignored(d.header.sender)) return;  // this server's own client (Population)
  switch (d.header.type) {
    case proto::MessageType::hello: return on_hello(d, from);
    case proto::MessageType::experience_batch: return on_batch(d, admitted, paired);
    case proto::MessageType::heartbeat: return on_heartbeat(d, admitted, paired);
    case proto::MessageType::snapshot_chunk:
    case proto::MessageType::cookie:
      unexpected_.fetch_add(1, std::memory_order_relaxed);  // servers take neither snapshots nor cookies
      return;
  }
}

// PROTOCOL.md §8: each sequence number once, in the window of the key it came under; the first
// datagram under the pair's key confirms the pair.
bool Listener::fresh(ClientEntry& c, std::uint64_t sequence, bool paired) {
  if (!(paired ? c.pair_window : c.window).accept(sequence)) {
    reject(proto::DecodeError::replayed);
    return false;
  }
  if (paired) c.confirmed = true;
  return true;
}

// PROTOCOL.md §4 (EXPERIENCE_BATCH): experiences of an admitted client, each datagram once.
void Listener::on_batch(const proto::DatagramView& d, ClientTable::Admitted admitted, bool paired) {
  const std::uint32_t session = d.header.session;
  proto::ExperienceBatchView batch;
  if (const auto e = batch.decode(d.payload); e != proto::DecodeError::ok) return reject(e);
  // HELLO before anything: a sender the session has not admitted creates no state.
  const auto [link, c] = admitted;
  if (c == nullptr) {
    // PROTOCOL.md §3: unknown_session and wrong_shape (check 11) before not_admitted (12).
    proto::Hello known;
    if (!core_.answer(session, known)) return reject(proto::DecodeError::unknown_session);
    if (known.state_size != batch.state_size() || known.action_size != batch.action_size()) {
      return reject(proto::DecodeError::wrong_shape);
    }
    return reject(proto::DecodeError::not_admitted);
  }
  if (!fresh(*c, d.header.sequence, paired)) return;
  std::uint64_t accepted = 0;
  if (const auto e = core_.ingest(session, d.header.sender, batch, accepted); e != proto::DecodeError::ok) {
    return reject(e);
  }
  ClientTable::heard(*link, *c, d.header.sequence);
  link->datagrams.fetch_add(1, std::memory_order_relaxed);
  experiences_.fetch_add(batch.count(), std::memory_order_relaxed);
}

// PROTOCOL.md §4: a client's HEARTBEAT says what it still holds and which snapshot it acts on.
void Listener::on_heartbeat(const proto::DatagramView& d, ClientTable::Admitted admitted, bool paired) {
  const std::uint32_t session = d.header.session;
  proto::Heartbeat hb;
  if (const auto e = proto::decode_heartbeat(d.payload, hb); e != proto::DecodeError::ok) return reject(e);
  if (!core_.known(session)) return reject(proto::DecodeError::unknown_session);
  const auto [link, c] = admitted;
  if (c == nullptr) return reject(proto::DecodeError::not_admitted);
  if (!fresh(*c, d.header.sequence, paired)) return;
  ClientTable::heard(*link, *c, d.header.sequence);
  // A client's lowest number it still holds, which is no more than it numbered: a HEARTBEAT
  // cannot make the server give up numbers the client never had.
  core_.forget_below(session, d.header.sender, std::min(hb.durable, hb.experiences));
  if (hb.snapshot_id != c->applied) {
    c->applied = hb.snapshot_id;
    c->stalled_rounds = 0;
  }
}

// Tagged with the session's key, or with a client's pairwise key when it has one (PROTOCOL.md §8).
void Listener::send_to(std::uint32_t session, proto::MessageType type, std::span<const std::uint8_t> payload,
                       const link::Address& to, const std::optional<proto::PairKeys>& pair) {
  const std::optional<proto::Key> key = pair ? std::nullopt : options_.key_for(session);
  proto::encode_message(type, session, id_, sequence_++, payload, datagram_,
                        pair ? &pair->transmit : key ? &*key : nullptr);
  if (!carriers_[to.link]->send(datagram_, to)) {
    send_errors_.fetch_add(1, std::memory_order_relaxed);
  } else {
    sent_.fetch_add(1, std::memory_order_relaxed);
  }
}

void Listener::send_chunks(std::uint32_t session, const std::vector<proto::SnapshotChunk>& chunks, ClientEntry& c) {
  for (const auto& chunk : chunks) {
    proto::encode_snapshot_chunk(chunk, payload_);
    send_to(session, proto::MessageType::snapshot_chunk, payload_, c.endpoint, c.pair);
  }
}

// PROTOCOL.md §4: to a client, a HEARTBEAT acknowledges how many of its
// experiences the snapshot `snapshot_id` was trained on.
void Listener::send_heartbeat(std::uint32_t session, ClientEntry& c) {
  c.durable_sent = core_.durable(session, c.sender);
  const proto::Heartbeat hb{static_cast<std::uint64_t>(steady_ns()), c.acked, c.acked_snapshot,
                            c.durable_sent, core_.quality(session)};
  proto::encode_heartbeat(hb, payload_);
  send_to(session, proto::MessageType::heartbeat, payload_, c.endpoint, c.pair);
}

void Listener::on_publish_timer(const boost::system::error_code& ec) {
  if (ec) return;
  core_.publish_all(*this);
  publish_timer_.expires_after(options_.publish_interval);
  publish_timer_.async_wait([this](const boost::system::error_code& e) { on_publish_timer(e); });
}

void Listener::on_heartbeat_timer(const boost::system::error_code& ec) {
  if (ec) return;
  const std::int64_t now = steady_ns();
  cookies_.rotate(now);
  for (const std::uint32_t session : core_.sessions()) {
    SessionLink& link = clients_.link_of(session);
    std::vector<HeardClient> heard;
    for (ClientEntry& c : link.clients) {
      if (!clients_.live(c, now)) continue;
      // PROTOCOL.md §4: a client that follows us (it reports a non-zero id) but has acted on
      // another snapshot than our newest for two rounds came to follow us (a failover,
      // follow_best) after our last publish: it gets the newest again, so that a client waiting
      // for weights (lockstep) is not left waiting for a change its waiting holds back.
      if (!link.latest.empty() && c.applied != 0 && c.applied != link.latest_id && ++c.stalled_rounds >= 2) {
        send_chunks(session, proto::split_snapshot(link.latest, link.latest_id, options_.chunk_bytes), c);
        c.stalled_rounds = 0;
      }
      send_heartbeat(session, c);
      heard.push_back({c.sender, carriers_[c.endpoint.link]->describe(c.endpoint),
                       1e-9 * static_cast<double>(now - c.heard_ns)});
    }
    std::lock_guard heard_lock(link.heard_mutex);
    link.heard = std::move(heard);
  }
  heartbeat_timer_.expires_after(options_.heartbeat_interval);
  heartbeat_timer_.async_wait([this](const boost::system::error_code& e) { on_heartbeat_timer(e); });
}

}  // namespace wirefit::server
