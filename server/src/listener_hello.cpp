// Admission at a client's HELLO (PROTOCOL.md §4, §8): replays refused, a cookie before anything
// is made, the session opened (or waited for), the client entered in its session's table and
// answered, paired with this instance when it pins the server's key.

#include <algorithm>
#include <boost/asio/post.hpp>
#include <spdlog/spdlog.h>

#include "listener.hpp"
#include "session.hpp"  // worth_logging

namespace wirefit::server {

void Listener::on_hello(const proto::DatagramView& d, const link::Address& from) {
  const std::uint32_t session = d.header.session;
  proto::Hello hello;
  if (const auto e = proto::decode_hello(d.payload, hello); e != proto::DecodeError::ok) return reject(e);
  if (hello.role != 0) return reject(proto::DecodeError::malformed);
  // A HELLO seen before, from whatever address (a replay sent with a spoofed source), is refused.
  if (SessionLink* known = clients_.find_link(session)) {
    for (const ClientEntry& e : known->clients) {
      if (e.sender == d.header.sender && !e.window.fresh(d.header.sequence)) {
        return reject(proto::DecodeError::replayed);
      }
    }
  }
  // PROTOCOL.md §8: nothing is created or sent beyond a 16-byte cookie until the sender
  // shows it receives at its address.
  // The COOKIE echoes the HELLO's challenge: a client takes only answers to its own HELLOs.
  if (!cookies_.valid(hello.cookie, from, session, d.header.sender)) {
    proto::encode_cookie({cookies_.issue(from, session, d.header.sender), hello.challenge}, payload_);
    cookies_sent_.fetch_add(1, std::memory_order_relaxed);
    return send_to(session, proto::MessageType::cookie, payload_, from);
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
        *same = {d.header.sender, d.header.sequence, from, hello};
      } else if (waiting.size() < options_.max_clients_per_session) {
        waiting.push_back({d.header.sender, d.header.sequence, from, hello});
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
  admit_client(session, d.header.sender, d.header.sequence, from, hello);
}

// A session being made (Core::open said pending) is ready, or will not be: admit the clients
// whose HELLOs waited for it, or forget them (I/O thread).
void Listener::session_opened(std::uint32_t session, bool created) {
  boost::asio::post(io_, [this, session, created] {
    const auto it = waiting_.find(session);
    if (it == waiting_.end()) return;
    const std::vector<WaitingHello> hellos = std::move(it->second);
    waiting_.erase(it);
    if (!created) return;
    for (const WaitingHello& w : hellos) admit_client(session, w.sender, w.sequence, w.from, w.hello);
  });
}

// A client HELLO for a session that exists (PROTOCOL.md §4): the client is admitted (an entry in
// the session's table) and answered.
void Listener::admit_client(std::uint32_t session, std::uint32_t sender, std::uint64_t sequence,
                            const link::Address& from, const proto::Hello& hello) {
  // PROTOCOL.md §8: a client that pins this server's key sends an exchange key; from then on
  // what this instance sends it is tagged with the key the two derive, which no other holder
  // of the session key has.
  // A client repeats its HELLO every few hundred milliseconds with the same exchange key: the key
  // derived at its first is kept.
  SessionLink& link = clients_.link_of(session);
  // PROTOCOL.md §8: a sender id is one client's while it is live.
  if (clients_.taken_elsewhere(link, sender, from)) return reject(proto::DecodeError::sender_in_use);
  const bool pairs = signing_ && !options_.insecure && hello.exchange_key != proto::Key{};
  const ClientEntry* known = ClientTable::find(link, sender, from);
  const bool same_pair = pairs && known != nullptr && known->pair && known->pair_of == hello.exchange_key;
  std::optional<proto::PairKeys> pair;  // derived anew unless the client repeats its exchange key
  if (pairs && !same_pair && !(pair = proto::server_pair_keys(exchange_, hello.exchange_key))) {
    return reject(proto::DecodeError::malformed);
  }
  const bool first = known == nullptr;
  ClientEntry* c = clients_.admit(link, sender, from);
  if (c == nullptr) return reject(proto::DecodeError::unknown_session);
  if (first && !options_.insecure && hello.exchange_key == proto::Key{} && worth_logging(++unpinned_admitted_)) {
    // PROTOCOL.md §8: a keyed robot that pins no server key takes weights from any key holder.
    spdlog::warn("session {}: client {:08x} pins no server key: any holder of the session key can drive it "
                 "(unpinned clients admitted: {})",
                 session, sender, unpinned_admitted_);
  }
  c->window.accept(sequence);
  if (!same_pair) {
    c->pair = pair;
    c->pair_of = hello.exchange_key;
    c->confirmed = false;
    c->pair_window = {};
  }
  ClientTable::heard(link, *c, sequence);
  proto::Hello answer;
  core_.answer(session, answer);
  if (pairs) answer.exchange_key = exchange_.public_key;
  answer.challenge = hello.challenge;
  proto::encode_hello(answer, payload_);
  if (signing_) {
    const proto::Signature signature =
        proto::sign_hello(session, id_, sender, std::span(payload_).first(proto::kHelloSignedSize), *signing_);
    std::copy(signature.begin(), signature.end(), payload_.begin() + proto::kHelloSignedSize);
  }
  send_to(session, proto::MessageType::hello, payload_, c->endpoint);
  // A client that joins late has the newest weights at once (§9), not at the next change.
  if (first && !link.latest.empty()) {
    send_chunks(session, proto::split_snapshot(link.latest, link.latest_id, options_.chunk_bytes), *c);
  }
}

}  // namespace wirefit::server
