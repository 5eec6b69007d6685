#include "datagram_transport.hpp"

#include <algorithm>
#include <boost/asio.hpp>
#include <stdexcept>

#include "wirefit/link/url.hpp"

#include "wirefit/common/learner.hpp"
#include "wirefit/common/snapshot.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit {

namespace asio = boost::asio;
namespace {

// Experiences per EXPERIENCE_BATCH datagram: as many as fit in the client's largest datagram.
std::size_t experiences_per_datagram(const ClientOptions& o) {
  const std::size_t record_bytes = proto::experience_record_size(static_cast<std::size_t>(o.state_size),
                                                                 static_cast<std::size_t>(o.action_size));
  return std::min<std::size_t>(
      0xffff, (o.max_datagram - proto::kOverhead - proto::kTagSize - proto::kBatchHeaderSize) / record_bytes);
}

}  // namespace

DatagramTransport::DatagramTransport(const ClientOptions& o, std::uint32_t id, const std::vector<link::Url>& servers)
    : options_(o),
      id_(id),
      per_datagram_(experiences_per_datagram(o)),
      ring_(o.state_size, o.action_size, std::max(o.resend_capacity, per_datagram_)),
      record_(o.state_size, o.action_size),
      flush_timer_(io_),
      hello_timer_(io_),
      burst_timer_(io_),
      servers_(std::chrono::duration_cast<std::chrono::nanoseconds>(o.server_timeout)),
      assembler_(exact_assembler()) {
  // Over UDP the servers are the ones named, their names resolved now; over DDS and a bus they
  // are found (§9). server_urls made sure of one scheme, and of one partition or bus.
  if (servers.front().scheme == link::Scheme::udp) {
    for (const link::Url& url : servers) {
      link::Address address;
      if (const std::string problem = link::udp_address(url.host, url.port, address); !problem.empty()) {
        throw std::runtime_error(problem);
      }
      servers_.add(address);
    }
  }
  link_ = link::open_link(io_, servers.front(), false, 1 << 21);
}

DatagramTransport::~DatagramTransport() {
  stop();
  link_->stop();
}

void DatagramTransport::start(TransportHost& host) {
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
  thread_.start();
}

// What is queued goes out before the thread stops.
void DatagramTransport::stop() {
  thread_.stop([this] { send_batches(); });
}

void DatagramTransport::flush() {
  asio::post(io_, [this] { send_batches(); });
}

void DatagramTransport::fill(ClientStats& s) const noexcept {
  s.pinned = pinned();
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
  s.server_alive = servers_.heard_within(followed_heard_ns_.load(std::memory_order_relaxed), steady_ns());
}

void DatagramTransport::send_to(const link::Address& to) {
  if (!link_->send(datagram_, to)) {
    send_errors_.fetch_add(1, std::memory_order_relaxed);
  } else {
    datagrams_sent_.fetch_add(1, std::memory_order_relaxed);
  }
}

// Go-back-N (PROTOCOL.md §6): a live server whose durable mark has not moved for a while although
// it has been sent more is missing something (a datagram lost on the way): send again from its mark.
void DatagramTransport::rewind_stalled() {
  const std::int64_t now = steady_ns();
  const std::int64_t after = 2 * std::chrono::duration_cast<std::chrono::nanoseconds>(options_.hello_interval).count();
  for (ServerEntry& server : servers_.all()) {
    if (!server.compatible || !servers_.alive(server, now) || server.durable >= server.cursor) continue;
    if (server.progress_ns == 0) server.progress_ns = now;  // first heard of: give it time
    if (now - server.progress_ns < after) continue;
    server.cursor = std::max(server.durable, ring_.oldest_held());
    server.progress_ns = now;
    rewinds_.fetch_add(1, std::memory_order_relaxed);
  }
}

// Number the queued experiences into the resend buffer, then send every server what it has not had
// (PROTOCOL.md §6): new experiences to the servers that are caught up, in as few datagrams as fit,
// one datagram for all of them; a server that restarted gets what it may have lost, from its last
// durable mark on, at most `kResendPerTick` datagrams per call so that it is not flooded.
void DatagramTransport::send_batches() {
  while (host_->next_experience(record_)) {
    const std::uint64_t number = ring_.store(record_.view());
    if (number >= ring_.capacity()) {
      const std::uint64_t gone = number - ring_.capacity();  // overwritten now
      for (ServerEntry& server : servers_.all()) {
        if (server.cursor <= gone) {
          skipped_.fetch_add(gone + 1 - server.cursor, std::memory_order_relaxed);
          server.cursor = gone + 1;
        }
      }
      if (gone >= durable_all_.load(std::memory_order_relaxed)) overwritten_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  rewind_stalled();
  const std::uint64_t numbered = ring_.numbered();
  int resent_datagrams = 0;
  while (true) {
    // The servers furthest behind first; those at the same place share a datagram. Past the resend
    // limit, only what was never sent goes out.
    std::uint64_t from = numbered;
    for (const ServerEntry& server : servers_.all()) {
      if (server.cursor < first_unsent_ && resent_datagrams >= kResendPerTick) continue;
      from = std::min(from, server.cursor);
    }
    if (from == numbered) break;
    const std::uint64_t to = std::min<std::uint64_t>(numbered, from + per_datagram_);
    writer_.begin(payload_, static_cast<std::uint16_t>(options_.state_size),
                  static_cast<std::uint16_t>(options_.action_size), from);
    ring_.add_to(writer_, from, to);
    // One sequence number; tagged once per key (PROTOCOL.md §8: a paired server's is its own).
    const std::uint64_t sequence = sequence_++;
    const proto::Key* tagged = nullptr;
    bool encoded = false;
    for (ServerEntry& server : servers_.all()) {
      if (server.cursor != from) continue;
      if (!encoded || key_for(server) != tagged) {
        tagged = key_for(server);
        proto::encode_message(proto::MessageType::experience_batch, options_.session, id_, sequence, payload_,
                              datagram_, tagged);
        encoded = true;
      }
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
void DatagramTransport::update_durable() {
  std::uint64_t all = ring_.numbered();
  for (const ServerEntry& server : servers_.all()) all = std::min(all, server.durable);
  // Monotone: a server found later has none of what the others acknowledged.
  durable_all_.store(std::max(all, durable_all_.load(std::memory_order_relaxed)), std::memory_order_relaxed);
}

void DatagramTransport::on_flush_timer(const boost::system::error_code& ec) {
  if (ec) return;
  send_batches();
  fail_over();
  count_servers();
  flush_timer_.expires_after(options_.flush_interval);
  flush_timer_.async_wait([this](const boost::system::error_code& e) { on_flush_timer(e); });
}

// §6 (several think servers): follow one server's weights; when it goes
// quiet, follow another that is alive.
void DatagramTransport::fail_over() {
  if (const int next = servers_.fail_over(followed_, steady_ns()); next >= 0) {
    follow(next);
    switches_.fetch_add(1, std::memory_order_relaxed);
  }
}

void DatagramTransport::follow_best() {
  if (const int best = servers_.best(followed_, steady_ns()); best >= 0) {
    follow(best);
    best_switches_.fetch_add(1, std::memory_order_relaxed);
  }
}

void DatagramTransport::follow(int index) {
  followed_ = index;
  followed_index_.store(index, std::memory_order_relaxed);
  abandoned_before_.fetch_add(assembler_.counters().abandoned, std::memory_order_relaxed);
  assembler_ = exact_assembler();  // ids of another server are not comparable
  abandoned_.store(0);
  followed_heard_ns_.store(servers_[index].heard_ns);
  followed_id_.store(servers_[index].sender, std::memory_order_relaxed);
  followed_quality_.store(servers_[index].quality, std::memory_order_relaxed);
}

void DatagramTransport::count_servers() {
  servers_known_.store(servers_.all().size(), std::memory_order_relaxed);
  servers_heard_.store(servers_.count_alive(steady_ns()), std::memory_order_relaxed);
}

// Only snapshots of the size this client's network gives are assembled.
proto::SnapshotAssembler DatagramTransport::exact_assembler() const {
  const NetworkShape shape = learner_shape(options_.state_size, options_.action_size, options_.parameters);
  return proto::SnapshotAssembler::exactly(
      encoded_snapshot_size(shape.parameter_count(), static_cast<std::size_t>(shape.inputs)) +
      (options_.server_public_key ? proto::kSignatureSize : 0));
}

std::unique_ptr<Transport> make_datagram_transport(const ClientOptions& options, std::uint32_t client_id,
                                                   const std::vector<link::Url>& servers) {
  return std::make_unique<DatagramTransport>(options, client_id, servers);
}

}  // namespace wirefit
