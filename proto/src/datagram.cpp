#include "wirefit/proto/datagram.hpp"

#include <algorithm>

#include "wirefit/proto/byte_io.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit::proto {

std::string_view to_string(DecodeError e) noexcept {
  switch (e) {
    case DecodeError::ok: return "ok";
    case DecodeError::truncated: return "truncated";
    case DecodeError::oversize: return "oversize";
    case DecodeError::bad_magic: return "bad_magic";
    case DecodeError::length_mismatch: return "length_mismatch";
    case DecodeError::checksum_mismatch: return "checksum_mismatch";
    case DecodeError::unsupported_version: return "unsupported_version";
    case DecodeError::unknown_type: return "unknown_type";
    case DecodeError::bad_flags: return "bad_flags";
    case DecodeError::malformed: return "malformed";
    case DecodeError::unknown_session: return "unknown_session";
    case DecodeError::not_admitted: return "not_admitted";
    case DecodeError::wrong_shape: return "wrong_shape";
    case DecodeError::unauthenticated: return "unauthenticated";
    case DecodeError::bad_tag: return "bad_tag";
    case DecodeError::replayed: return "replayed";
    case DecodeError::rate_limited: return "rate_limited";
    case DecodeError::sender_in_use: return "sender_in_use";
  }
  return "unknown";
}

void encode_datagram(const Header& h, std::span<const std::uint8_t> payload,
                     std::vector<std::uint8_t>& out, const Key* key) {
  out.clear();
  ByteWriter w(out);
  w.u32(kMagic);
  w.u16(h.version);
  w.u8(static_cast<std::uint8_t>(h.type));
  w.u8(key != nullptr ? static_cast<std::uint8_t>(h.flags | kAuthenticated) : h.flags);
  w.u32(h.session);
  w.u32(h.sender);
  w.u64(h.sequence);
  w.u32(static_cast<std::uint32_t>(payload.size()));
  w.bytes(payload);
  if (key != nullptr) {
    // PROTOCOL.md §8: the payload sealed in place, the header as associated data.
    const std::span<std::uint8_t> bytes(out);
    const Tag tag = seal_payload(bytes.subspan(kHeaderSize), bytes.first(kHeaderSize), *key);
    w.bytes(tag);
  }
  w.u32(crc32_of(out));
}

DecodeError unseal(DatagramView& d, const Key* key, std::span<std::uint8_t> plain) noexcept {
  if (key == nullptr) return d.authenticated() ? DecodeError::bad_tag : DecodeError::ok;
  if (!d.authenticated()) return DecodeError::unauthenticated;
  if (plain.size() < d.payload.size()) return DecodeError::oversize;  // a receiver's buffer too small
  if (!open_payload(d.payload, d.head, d.tag, *key, plain.data())) return DecodeError::bad_tag;
  d.payload = plain.first(d.payload.size());
  return DecodeError::ok;
}

DecodeError decode_datagram(std::span<const std::uint8_t> d, DatagramView& out,
                            std::size_t max_size) noexcept {
  // PROTOCOL.md §3: the checks, in this order.
  if (d.size() > max_size) return DecodeError::oversize;
  if (d.size() < kOverhead) return DecodeError::truncated;
  ByteReader r(d);
  if (r.u32() != kMagic) return DecodeError::bad_magic;
  Header h;
  h.version = r.u16();
  const std::uint8_t type = r.u8();
  h.flags = r.u8();
  h.session = r.u32();
  h.sender = r.u32();
  h.sequence = r.u64();
  const std::uint32_t length = r.u32();
  const std::size_t tag = (h.flags & kAuthenticated) != 0 ? kTagSize : 0;
  if (static_cast<std::uint64_t>(length) + tag + kOverhead != d.size()) return DecodeError::length_mismatch;
  ByteReader trailer(d.subspan(d.size() - kTrailerSize));
  if (trailer.u32() != crc32_of(d.first(d.size() - kTrailerSize))) return DecodeError::checksum_mismatch;
  if (h.version != kVersion) return DecodeError::unsupported_version;
  if (type < 1 || type > 5) return DecodeError::unknown_type;
  if ((h.flags & ~kAuthenticated) != 0) return DecodeError::bad_flags;
  h.type = static_cast<MessageType>(type);
  out.header = h;
  out.payload = d.subspan(kHeaderSize, length);
  out.head = d.first(kHeaderSize);
  out.tag = d.subspan(kHeaderSize + length, tag);
  return DecodeError::ok;
}

bool same_learner(const Hello& a, const Hello& b) {
  if (a.state_size != b.state_size || a.action_size != b.action_size) return false;
  if (a.parameters.replay_capacity == b.parameters.replay_capacity) return a.parameter_digest == b.parameter_digest;
  LearnerParameters p = a.parameters;
  p.replay_capacity = b.parameters.replay_capacity;
  return parameter_digest(p) == b.parameter_digest;
}

void encode_hello(const Hello& hello, std::vector<std::uint8_t>& out) {
  out.clear();
  ByteWriter w(out);
  w.u32(hello.state_size);
  w.u32(hello.action_size);
  w.u8(hello.role);
  w.u64(hello.parameters.seed);
  write_parameter_record(w, hello.parameters);  // PROTOCOL.md §4: the parameter block
  w.u32(parameter_digest(hello.parameters));   // over the block and the state block
  w.bytes(hello.cookie);
  w.bytes(hello.exchange_key);
  w.bytes(hello.challenge);
  w.bytes(hello.signature);
  write_state_scaling(w, hello.parameters);   // a fixed scaling's state block, after the signed bytes
}

void encode_cookie(const CookieAnswer& answer, std::vector<std::uint8_t>& out) {
  out.clear();
  ByteWriter w(out);
  w.bytes(answer.cookie);
  w.bytes(answer.challenge);
}

DecodeError decode_cookie(std::span<const std::uint8_t> payload, CookieAnswer& out) noexcept {
  if (payload.size() != kCookiePayloadSize) return DecodeError::malformed;
  std::copy_n(payload.begin(), kCookieSize, out.cookie.begin());
  std::copy_n(payload.begin() + kCookieSize, out.challenge.size(), out.challenge.begin());
  return DecodeError::ok;
}

DecodeError decode_hello(std::span<const std::uint8_t> p, Hello& out) noexcept {
  static_assert(kHelloSize == 17 + parameter_record_size() + 4 + kCookieSize + kKeySize + 16 + kSignatureSize);
  if (p.size() < kHelloSize) return DecodeError::malformed;
  ByteReader r(p);
  Hello h;
  h.state_size = r.u32();
  h.action_size = r.u32();
  h.role = r.u8();
  h.parameters.seed = r.u64();
  const bool record_ok = read_parameter_record(r, h.parameters);
  h.parameter_digest = r.u32();
  for (std::uint8_t& b : h.cookie) b = r.u8();
  for (std::uint8_t& b : h.exchange_key) b = r.u8();
  for (std::uint8_t& b : h.challenge) b = r.u8();
  for (std::uint8_t& b : h.signature) b = r.u8();
  if (!record_ok) return DecodeError::malformed;
  if (h.role > 1 || h.state_size == 0 || h.action_size == 0 || h.state_size > 0xffff || h.action_size > 0xffff) {
    return DecodeError::malformed;
  }
  if (p.size() != hello_size(h.parameters, h.state_size)) return DecodeError::malformed;
  try {
    // The state block is bound to the signed bytes by the digest, which covers it.
    const std::uint32_t digest = crc32_continue(crc32_of(p.subspan(17, parameter_record_size())), p.subspan(kHelloSize));
    if (h.parameter_digest != digest || !read_state_scaling(r, h.state_size, h.parameters)) {
      return DecodeError::malformed;
    }
    if (!h.parameters.validate().empty()) return DecodeError::malformed;
  } catch (...) {
    return DecodeError::malformed;
  }
  out = h;
  return DecodeError::ok;
}

void ExperienceBatchWriter::begin(std::vector<std::uint8_t>& out, std::uint16_t state_size,
                                  std::uint16_t action_size, std::uint64_t first) {
  out.clear();
  out_ = &out;
  state_ = state_size;
  action_ = action_size;
  count_ = 0;
  ByteWriter w(out);
  w.u16(state_size);
  w.u16(action_size);
  w.u16(0);  // count, patched by add
  w.u64(first);
}

void append_experience_record(std::vector<std::uint8_t>& out, std::size_t state_size,
                              std::size_t action_size, const ExperienceView& e) {
  ByteWriter w(out);
  w.u8(static_cast<std::uint8_t>((e.terminal ? kTerminal : 0) | (e.invalid ? kInvalid : 0) |
                                 (e.irrelevant ? kIrrelevant : 0)));
  w.f64(e.reward);
  for (std::size_t i = 0; i < state_size; ++i) w.f64(e.state[i]);
  for (std::size_t i = 0; i < action_size; ++i) w.f64(e.action[i]);
  for (std::size_t i = 0; i < state_size; ++i) w.f64(i < e.next_state.size() ? e.next_state[i] : 0.0);
}

bool read_experience_record(std::span<const std::uint8_t> record, ExperienceRecord& out) noexcept {
  ByteReader r(record);
  const std::uint8_t flags = r.u8();
  out.reward = r.f64();
  for (double& v : out.state) v = r.f64();
  for (double& v : out.action) v = r.f64();
  for (double& v : out.next_state) v = r.f64();
  out.terminal = (flags & kTerminal) != 0;
  out.invalid = (flags & kInvalid) != 0;
  out.irrelevant = (flags & kIrrelevant) != 0;
  return r.ok() && (flags & ~(kTerminal | kInvalid | kIrrelevant)) == 0;
}

void ExperienceBatchWriter::add(const ExperienceView& e) {
  append_experience_record(*out_, state_, action_, e);
  ++count_;
  (*out_)[4] = static_cast<std::uint8_t>(count_);
  (*out_)[5] = static_cast<std::uint8_t>(count_ >> 8);
}

void ExperienceBatchWriter::add_encoded(std::span<const std::uint8_t> records, std::uint16_t n) {
  out_->insert(out_->end(), records.begin(), records.end());
  count_ = static_cast<std::uint16_t>(count_ + n);
  (*out_)[4] = static_cast<std::uint8_t>(count_);
  (*out_)[5] = static_cast<std::uint8_t>(count_ >> 8);
}

DecodeError ExperienceBatchView::decode(std::span<const std::uint8_t> p) noexcept {
  if (p.size() < kBatchHeaderSize) return DecodeError::malformed;
  ByteReader r(p);
  const std::uint16_t state = r.u16(), action = r.u16(), count = r.u16();
  const std::uint64_t first = r.u64();
  if (state == 0 || action == 0 || count == 0 || first > ~0ULL - count) return DecodeError::malformed;
  const std::size_t record = experience_record_size(state, action);
  if (p.size() != kBatchHeaderSize + record * count) return DecodeError::malformed;
  for (std::size_t i = 0; i < count; ++i) {
    if ((p[kBatchHeaderSize + i * record] & ~(kTerminal | kInvalid | kIrrelevant)) != 0) {
      return DecodeError::malformed;
    }
  }
  payload_ = p;
  state_ = state;
  action_ = action;
  count_ = count;
  first_ = first;
  return DecodeError::ok;
}

void ExperienceBatchView::read(std::size_t i, ExperienceRecord& out) const noexcept {
  read_experience_record(record(i), out);
}

std::span<const std::uint8_t> ExperienceBatchView::record(std::size_t i) const noexcept {
  const std::size_t size = experience_record_size(state_, action_);
  return payload_.subspan(kBatchHeaderSize + i * size, size);
}

void encode_snapshot_chunk(const SnapshotChunk& c, std::vector<std::uint8_t>& out) {
  out.clear();
  ByteWriter w(out);
  w.u64(c.snapshot_id);
  w.u32(c.total_size);
  w.u16(c.index);
  w.u16(c.count);
  w.bytes(c.bytes);
}

DecodeError decode_snapshot_chunk(std::span<const std::uint8_t> p, SnapshotChunk& out) noexcept {
  if (p.size() <= kChunkHeaderSize) return DecodeError::malformed;
  ByteReader r(p);
  SnapshotChunk c;
  c.snapshot_id = r.u64();
  c.total_size = r.u32();
  c.index = r.u16();
  c.count = r.u16();
  c.bytes = p.subspan(kChunkHeaderSize);
  if (c.count == 0 || c.index >= c.count || c.total_size == 0 || c.bytes.size() > c.total_size) {
    return DecodeError::malformed;
  }
  out = c;
  return DecodeError::ok;
}

std::vector<SnapshotChunk> split_snapshot(std::span<const std::uint8_t> s, std::uint64_t id,
                                          std::size_t chunk_bytes) {
  // PROTOCOL.md §5: count = ceil(total / limit); every chunk but the last holds ceil(total / count).
  const std::size_t count = (s.size() + chunk_bytes - 1) / chunk_bytes;
  const std::size_t each = (s.size() + count - 1) / count;
  std::vector<SnapshotChunk> chunks;
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t from = i * each, to = std::min(s.size(), from + each);
    chunks.push_back({id, static_cast<std::uint32_t>(s.size()), static_cast<std::uint16_t>(i),
                      static_cast<std::uint16_t>(count), s.subspan(from, to - from)});
  }
  return chunks;
}

void encode_heartbeat(const Heartbeat& h, std::vector<std::uint8_t>& out) {
  out.clear();
  ByteWriter w(out);
  w.u64(h.time_ns);
  w.u64(h.experiences);
  w.u64(h.snapshot_id);
  w.u64(h.durable);
  w.f64(h.quality);
}

DecodeError decode_heartbeat(std::span<const std::uint8_t> p, Heartbeat& out) noexcept {
  if (p.size() != kHeartbeatSize) return DecodeError::malformed;
  ByteReader r(p);
  out.time_ns = r.u64();
  out.experiences = r.u64();
  out.snapshot_id = r.u64();
  out.durable = r.u64();
  out.quality = r.f64();
  return DecodeError::ok;
}

}  // namespace wirefit::proto
