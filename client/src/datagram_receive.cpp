// A server's datagram at the client (PROTOCOL.md §4, §8, §9): checked (session, source, tag,
// instance, replay) and dispatched by type: a HELLO says whether the server agrees with this
// client's learner, a HEARTBEAT acknowledges, SNAPSHOT_CHUNKs of the followed server make weights.

#include "datagram_transport.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit {

void DatagramTransport::handle(std::span<const std::uint8_t> bytes, const link::Address& from) {
  received_.fetch_add(1, std::memory_order_relaxed);
  proto::DatagramView d;
  if (const auto e = proto::decode_datagram(bytes, d); e != proto::DecodeError::ok) return reject(e);
  int index = servers_.find(from);
  if (d.header.session != options_.session) {
    ignored_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (index < 0) {
    // Only a server's first answer, a COOKIE under the session's key that echoes this client's
    // announcement, makes a server known (§9): the other clients of the partition send HELLOs
    // too, and never COOKIEs.
    if (!link_->discovers() || d.header.type != proto::MessageType::cookie) {
      ignored_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (const auto e = proto::unseal(d, key(), plain_); e != proto::DecodeError::ok) return reject(e);
    proto::CookieAnswer answer;
    if (const auto e = proto::decode_cookie(d.payload, answer); e != proto::DecodeError::ok) return reject(e);
    if (answer.challenge != announce_challenge_) return reject(proto::DecodeError::replayed);
    if ((index = servers_.discovered(from, followed_, ring_.oldest_held(), steady_ns())) < 0) {
      ignored_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    count_servers();
    return take_cookie(servers_[index], answer);
  }
  ServerEntry& server = servers_[index];
  const bool from_current = server.sender != 0 && d.header.sender == server.sender;
  // PROTOCOL.md §8: nothing is used before its tag is checked and its payload opened, nor twice. A pinned client takes
  // chunks and heartbeats only under the key it shares with the instance it verified.
  const proto::Key* tag_key = key();
  const bool paired_type = d.header.type != proto::MessageType::hello && d.header.type != proto::MessageType::cookie;
  if (pinned() && paired_type) {
    if (!from_current || !server.pair) return reject(proto::DecodeError::unauthenticated);
    tag_key = &server.pair->receive;
  }
  if (const auto e = proto::unseal(d, tag_key, plain_); e != proto::DecodeError::ok) return reject(e);
  if (server.retired(d.header.sender)) return reject(proto::DecodeError::replayed);  // an old instance's
  if (d.header.type == proto::MessageType::cookie) {
    // An answer to none of this client's HELLOs (forged by a key holder, or an old one replayed)
    // is refused as a replay.
    proto::CookieAnswer answer;
    if (const auto e = proto::decode_cookie(d.payload, answer); e != proto::DecodeError::ok) return reject(e);
    if (!server.answers_ours(answer.challenge) &&
        !(link_->discovers() && answer.challenge == announce_challenge_)) {
      return reject(proto::DecodeError::replayed);
    }
    return take_cookie(server, answer);
  }
  proto::Hello hello;                            // a server's HELLO, decoded once
  std::optional<proto::PairKeys> verified_pair;  // set once a pinned client verified it
  if (d.header.type == proto::MessageType::hello) {
    if (const auto e = proto::decode_hello(d.payload, hello); e != proto::DecodeError::ok) return reject(e);
    if (pinned() && !verify_hello(server, d, from_current, hello, verified_pair)) return;
  }
  if (server.sender != d.header.sender) new_instance(index, d.header.sender, verified_pair.has_value());
  if (verified_pair) server.pair = verified_pair;
  if (!server.window.accept(d.header.sequence)) return reject(proto::DecodeError::replayed);
  bool heard = false;
  switch (d.header.type) {
    case proto::MessageType::hello: heard = on_hello(index, hello); break;
    case proto::MessageType::heartbeat: heard = on_heartbeat(index, d); break;
    case proto::MessageType::snapshot_chunk: heard = on_chunk(index, d); break;
    case proto::MessageType::experience_batch:
      ignored_.fetch_add(1, std::memory_order_relaxed);  // servers do not send experiences
      return;
    case proto::MessageType::cookie: return;  // taken above
  }
  if (!heard) return;
  server.heard_ns = steady_ns();
  if (followed_ < 0 && server.compatible) follow(index);
  if (index == followed_) followed_heard_ns_.store(server.heard_ns, std::memory_order_relaxed);
}

// A server's answer to this client's HELLO (PROTOCOL.md §4): whether it trains the same learner
// (it may have capped the replay capacity). False when the datagram does not count as heard.
bool DatagramTransport::on_hello(int index, const proto::Hello& hello) {
  ServerEntry& server = servers_[index];
  server.compatible = proto::same_learner(hello, host_->hello());
  if (!server.compatible) {
    reject(proto::DecodeError::wrong_shape);
    if (followed_ == index) {
      followed_ = -1;
      followed_index_.store(-1, std::memory_order_relaxed);
    }
    return false;
  }
  return true;
}

// PROTOCOL.md §4, §6: what the followed server trained on, and what this server made durable.
bool DatagramTransport::on_heartbeat(int index, const proto::DatagramView& d) {
  ServerEntry& server = servers_[index];
  proto::Heartbeat hb;
  if (const auto e = proto::decode_heartbeat(d.payload, hb); e != proto::DecodeError::ok) {
    reject(e);
    return false;
  }
  if (index == followed_) host_->acknowledged(hb.experiences, hb.snapshot_id);
  server.quality = hb.quality;
  if (index == followed_) followed_quality_.store(hb.quality, std::memory_order_relaxed);
  if (hb.durable != server.durable) server.progress_ns = steady_ns();
  server.durable = std::min(hb.durable, ring_.numbered());
  update_durable();
  return true;
}

// PROTOCOL.md §5: the followed server's chunks, reassembled; a whole snapshot (its signature
// checked when the client pins the server's key) is offered to the client.
bool DatagramTransport::on_chunk(int index, const proto::DatagramView& d) {
  const ServerEntry& server = servers_[index];
  proto::SnapshotChunk chunk;
  if (const auto e = proto::decode_snapshot_chunk(d.payload, chunk); e != proto::DecodeError::ok) {
    reject(e);
    return false;
  }
  if (!server.compatible) {
    ignored_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  if (followed_ < 0) follow(index);
  if (index != followed_) {
    ignored_.fetch_add(1, std::memory_order_relaxed);
    return true;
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
  return true;
}

}  // namespace wirefit
