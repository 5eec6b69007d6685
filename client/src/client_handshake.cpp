// The client's side of the handshakes (PROTOCOL.md §4, §8, §9): HELLOs to the servers it knows
// (echoing each one's cookie and carrying its challenge), announcements to every peer of a bus,
// cookies taken, a pinned server's HELLO verified, and a server's new instance handled.

#include <algorithm>

#include "datagram_transport.hpp"

namespace wirefit {

// HELLO to one server, echoing the cookie it gave this client (PROTOCOL.md §8; zeros: none yet).
void DatagramTransport::send_hello(const ServerEntry& server) {
  std::copy(server.cookie.begin(), server.cookie.end(), hello_payload_.begin() + proto::kHelloCookieOffset);
  std::copy(server.challenge.begin(), server.challenge.end(), hello_payload_.begin() + proto::kHelloChallengeOffset);
  proto::encode_message(proto::MessageType::hello, options_.session, id_, sequence_++, hello_payload_, datagram_,
                        key());
  send_to(server.address);
}

// §9: over a bus, a HELLO without a cookie to every peer, which every server of the session
// answers with a COOKIE; a server is taken once that COOKIE's tag checks. Sent with every HELLO
// round, and at once when a new peer can hear this client.
void DatagramTransport::announce() {
  if (!link_->discovers()) return;
  std::fill_n(hello_payload_.begin() + proto::kHelloCookieOffset, proto::Cookie{}.size(), std::uint8_t{0});
  std::copy(announce_challenge_.begin(), announce_challenge_.end(),
            hello_payload_.begin() + proto::kHelloChallengeOffset);
  proto::encode_message(proto::MessageType::hello, options_.session, id_, sequence_++, hello_payload_, datagram_,
                        key());
  send_to(link_->broadcast());
}

// A peer can now hear (or answer) this client, but may not yet take what it sends: DDS matches
// the two ends of a pair one after the other. Announce at once and again after 5, 10, 20 and
// 40 ms, so that a server found late answers within milliseconds, not at the next HELLO round.
void DatagramTransport::joined() {
  announce();
  burst_left_ = 4;
  burst_delay_ = std::chrono::milliseconds(5);
  burst_timer_.expires_after(burst_delay_);
  burst_timer_.async_wait([this](const boost::system::error_code& e) { on_burst_timer(e); });
}

void DatagramTransport::on_burst_timer(const boost::system::error_code& ec) {
  if (ec || burst_left_ == 0) return;
  announce();
  if (--burst_left_ == 0) return;
  burst_delay_ *= 2;
  burst_timer_.expires_after(burst_delay_);
  burst_timer_.async_wait([this](const boost::system::error_code& e) { on_burst_timer(e); });
}

void DatagramTransport::on_hello_timer(const boost::system::error_code& ec) {
  if (ec) return;
  announce();
  for (const ServerEntry& server : servers_.all()) send_hello(server);
  // PROTOCOL.md §4: the followed server hears the id of the snapshot acted on, the others 0.
  for (int i = 0; i < servers_.size(); ++i) {
    const proto::Heartbeat hb{static_cast<std::uint64_t>(steady_ns()), experiences_sent_.load(),
                              i == followed_ ? host_->applied_id() : 0, ring_.oldest_held()};
    proto::encode_heartbeat(hb, payload_);
    proto::encode_message(proto::MessageType::heartbeat, options_.session, id_, sequence_++, payload_, datagram_,
                          key_for(servers_[i]));
    send_to(servers_[i].address);
  }
  if (options_.follow_best) follow_best();
  hello_timer_.expires_after(options_.hello_interval);
  hello_timer_.async_wait([this](const boost::system::error_code& e) { on_hello_timer(e); });
}

// A COOKIE that answers one of this client's HELLOs (PROTOCOL.md §8) changes nothing but the
// cookie: it is under the session's key, which every robot of the session holds, so it moves no
// replay window and proves no instance. A new cookie is echoed at once, at most once a quarter of
// the HELLO interval (else at the next HELLO round), so that COOKIEs cannot make this client flood.
void DatagramTransport::take_cookie(ServerEntry& server, const proto::CookieAnswer& answer) {
  cookies_.fetch_add(1, std::memory_order_relaxed);
  if (answer.cookie == server.cookie) return;
  server.cookie = answer.cookie;  // a new one (first contact, a restart, a rotation)
  const std::int64_t now = steady_ns();
  const std::int64_t spacing = std::chrono::duration_cast<std::chrono::nanoseconds>(options_.hello_interval).count() / 4;
  if (server.cookie_hello_ns != 0 && now - server.cookie_hello_ns < spacing) return;
  server.cookie_hello_ns = now;
  send_hello(server);
}

// PROTOCOL.md §8, the restart handshake: a server HELLO counts only if the pinned key signed it
// for this client and this session, over the challenge of this client's latest HELLO (or, from
// the instance already verified, the one before) and with a usable exchange key, whose pairwise
// keys are `pair`. Counted otherwise.
bool DatagramTransport::verify_hello(const ServerEntry& server, const proto::DatagramView& d, bool from_current,
                                     const proto::Hello& hello, std::optional<proto::PairKeys>& pair) {
  const bool challenge_ok =
      hello.challenge == server.challenge || (from_current && hello.challenge == server.previous_challenge);
  if (!challenge_ok || hello.exchange_key == proto::Key{} ||
      !proto::hello_signature_valid(options_.session, d.header.sender, id_, d.payload.first(proto::kHelloSignedSize),
                                    hello.signature, *options_.server_public_key) ||
      !(pair = proto::client_pair_keys(exchange_, hello.exchange_key))) {
    hellos_bad_signature_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  return true;
}

// A server picks a new sender id when it starts: this one restarted, and its snapshot ids need not
// continue the old ones.
void DatagramTransport::new_instance(int index, std::uint32_t sender, bool verified) {
  ServerEntry& server = servers_[index];
  if (server.sender != 0 && index == followed_) {
    follow(index);
    restarts_.fetch_add(1, std::memory_order_relaxed);
  }
  if (server.sender != 0) {
    // What the old instance had not made durable may be lost: send it again from its last
    // durable mark (the new instance skips what it kept, by our numbering).
    server.cursor = std::min(server.cursor, std::max(server.durable, ring_.oldest_held()));
    server.progress_ns = steady_ns();
  }
  server.retire(server.sender);
  server.sender = sender;
  if (index == followed_) followed_id_.store(server.sender, std::memory_order_relaxed);
  server.window = {};
  if (verified) {
    // A new instance proved itself: its answer to this challenge must not serve twice.
    server.previous_challenge = server.challenge;
    server.challenge = proto::random_challenge();
  }
}

}  // namespace wirefit
