// The UDP wire format (proto/PROTOCOL.md): the header layout read without the
// decoder, every field boundary, every truncation length, every single-bit
// flip, each refusal reason, and snapshot reassembly under loss,
// duplication, reordering and mixing.
#include <gtest/gtest.h>

#include <cmath>

#include <algorithm>
#include <cstring>
#include <vector>

#include "wirefit/proto/byte_io.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/proto/snapshot_assembler.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit::proto {
namespace {

std::vector<std::uint8_t> sample_datagram(std::size_t payload_size = 37) {
  std::vector<std::uint8_t> payload(payload_size);
  for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(i * 7 + 1);
  Header h;
  h.type = MessageType::experience_batch;
  h.session = 0x01020304;
  h.sender = 0xa0b0c0d0;
  h.sequence = 0x1122334455667788ULL;
  std::vector<std::uint8_t> out;
  encode_datagram(h, payload, out);
  return out;
}

// PROTOCOL.md §2, byte by byte.
TEST(Datagram, HeaderLayoutByHand) {
  const auto d = sample_datagram();
  ASSERT_EQ(d.size(), kOverhead + 37);
  const std::vector<std::uint8_t> head(d.begin(), d.begin() + 28);
  const std::vector<std::uint8_t> want{'W', 'F', 'D', 'G', 10, 0, 2, 0,
                                       0x04, 0x03, 0x02, 0x01, 0xd0, 0xc0, 0xb0, 0xa0,
                                       0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11,
                                       37, 0, 0, 0};
  EXPECT_EQ(head, want);
  const std::uint32_t crc = crc32_of(std::span(d).first(d.size() - 4));
  EXPECT_EQ(d[d.size() - 4], crc & 0xff);
  EXPECT_EQ(d[d.size() - 1], crc >> 24);
  DatagramView v;
  ASSERT_EQ(decode_datagram(d, v), DecodeError::ok);
  EXPECT_EQ(v.header.session, 0x01020304u);
  EXPECT_EQ(v.header.sender, 0xa0b0c0d0u);
  EXPECT_EQ(v.header.sequence, 0x1122334455667788ULL);
  EXPECT_EQ(v.header.type, MessageType::experience_batch);
  ASSERT_EQ(v.payload.size(), 37u);
  EXPECT_EQ(v.payload[1], 8);
}

TEST(Datagram, EveryTruncationIsRefused) {
  const auto d = sample_datagram();
  for (std::size_t n = 0; n < d.size(); ++n) {
    DatagramView v;
    const DecodeError e = decode_datagram(std::span(d).first(n), v);
    EXPECT_EQ(e, n < kOverhead ? DecodeError::truncated : DecodeError::length_mismatch) << n;
  }
}

TEST(Datagram, EverySingleBitFlipIsRefused) {
  const auto d = sample_datagram();
  for (std::size_t bit = 0; bit < d.size() * 8; ++bit) {
    auto bad = d;
    bad[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    DatagramView v;
    const DecodeError e = decode_datagram(bad, v);
    const std::size_t byte = bit / 8;
    if (byte < 4) {
      EXPECT_EQ(e, DecodeError::bad_magic) << bit;
    } else if ((byte >= 24 && byte < 28) || bit == 7 * 8) {  // the length, or the tag's flag (§8)
      EXPECT_EQ(e, DecodeError::length_mismatch) << bit;
    } else {
      EXPECT_EQ(e, DecodeError::checksum_mismatch) << bit;
    }
  }
}

/// Re-seal a datagram after editing its header (a well-formed datagram with a bad field).
void reseal(std::vector<std::uint8_t>& d) {
  const std::uint32_t crc = crc32_of(std::span(d).first(d.size() - 4));
  for (int i = 0; i < 4; ++i) d[d.size() - 4 + i] = static_cast<std::uint8_t>(crc >> (8 * i));
}

TEST(Datagram, FieldBoundariesAndReasons) {
  DatagramView v;
  // 1 (no durable acknowledgements), 2 (no tags), 3 (no restart handshake), 4 (no scaling), 5 (no quality),
  // 6 (no learner algorithm in HELLO), 7 (no conditioned values), 8 (no stored values), 9 (COOKIEs
  // that echo no challenge, no client-to-server pair key), a future one
  for (const int version : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11}) {
    auto d = sample_datagram();
    d[4] = static_cast<std::uint8_t>(version);
    reseal(d);
    EXPECT_EQ(decode_datagram(d, v), DecodeError::unsupported_version);
  }
  auto d = sample_datagram();
  for (int type : {0, 6, 255}) {
    d = sample_datagram();
    d[6] = static_cast<std::uint8_t>(type);
    reseal(d);
    EXPECT_EQ(decode_datagram(d, v), DecodeError::unknown_type) << type;
  }
  for (int type : {1, 5}) {  // the first and last known types
    d = sample_datagram();
    d[6] = static_cast<std::uint8_t>(type);
    reseal(d);
    EXPECT_EQ(decode_datagram(d, v), DecodeError::ok) << type;
  }
  d = sample_datagram();
  d[7] = 0x80;
  reseal(d);
  EXPECT_EQ(decode_datagram(d, v), DecodeError::bad_flags);
  // Size limit: exactly the limit passes, one byte more is oversize.
  d = sample_datagram(100);
  EXPECT_EQ(decode_datagram(d, v, d.size()), DecodeError::ok);
  EXPECT_EQ(decode_datagram(d, v, d.size() - 1), DecodeError::oversize);
  // An empty payload is a valid datagram (the overhead exactly).
  d = sample_datagram(0);
  EXPECT_EQ(d.size(), kOverhead);
  EXPECT_EQ(decode_datagram(d, v), DecodeError::ok);
  EXPECT_TRUE(v.payload.empty());
  // Trailing garbage after a good datagram.
  d = sample_datagram();
  d.push_back(0);
  EXPECT_EQ(decode_datagram(d, v), DecodeError::length_mismatch);
}

TEST(Messages, HelloRoundTripAndBounds) {
  Hello h;
  h.state_size = 7;
  h.action_size = 2;
  h.role = 1;
  h.parameters.advantage_k = 0.35;
  h.parameters.hidden = 12;
  h.parameters.wires = 5;
  h.parameters.seed = 0x0102030405060708ULL;
  h.parameters.divergence.window = 17;
  h.parameters.derivatives = wirefit::DerivativeMode::finite_difference_top;
  h.parameters.wire_bound = 0.75;
  h.parameters.train_newest = true;
  std::vector<std::uint8_t> p;
  encode_hello(h, p);
  ASSERT_EQ(p.size(), kHelloSize);
  // Layout: sizes, role, seed, then the parameter block starting with hidden and wires.
  EXPECT_EQ(p[0], 7);
  EXPECT_EQ(p[4], 2);
  EXPECT_EQ(p[8], 1);
  EXPECT_EQ(p[9], 0x08);  // seed, little-endian
  EXPECT_EQ(p[16], 0x01);
  EXPECT_EQ(p[17], 12);
  EXPECT_EQ(p[21], 5);
  Hello back;
  ASSERT_EQ(decode_hello(p, back), DecodeError::ok);
  EXPECT_EQ(back.state_size, 7u);
  EXPECT_EQ(back.action_size, 2u);
  EXPECT_EQ(back.role, 1);
  EXPECT_EQ(back.parameters.advantage_k, 0.35);
  EXPECT_EQ(back.parameters.hidden, 12);
  EXPECT_EQ(back.parameters.wires, 5);
  EXPECT_EQ(back.parameters.seed, h.parameters.seed);
  EXPECT_EQ(back.parameters.divergence.window, 17);
  EXPECT_EQ(back.parameters.derivatives, wirefit::DerivativeMode::finite_difference_top);
  EXPECT_EQ(back.parameters.wire_bound, 0.75);
  EXPECT_TRUE(back.parameters.train_newest);
  EXPECT_FALSE(back.parameters.rate_counts_bias);
  EXPECT_EQ(p[17 + 80 + 8], 1);  // train_newest, after the wire bound at the block's end
  EXPECT_EQ(kHelloSize, 337u);
  // The learner's algorithm and the modern learner's parameters close the block (PROTOCOL.md §4).
  Hello modern = h;
  modern.parameters.algorithm = wirefit::Algorithm::modern;
  modern.parameters.modern.hidden2 = 33;
  modern.parameters.modern.batch = 100;
  modern.parameters.modern.tau = 0.01;
  modern.parameters.modern.twin = false;
  modern.parameters.modern.relevance = 4;
  modern.parameters.modern.n_step = 3;
  std::vector<std::uint8_t> m;
  encode_hello(modern, m);
  EXPECT_EQ(m[17 + 103], 1);       // algorithm: modern
  EXPECT_EQ(m[17 + 104], 33);      // hidden2
  EXPECT_EQ(m[17 + 108], 100);     // batch
  double tau = 0.0;
  std::memcpy(&tau, m.data() + 17 + 120, 8);
  EXPECT_EQ(tau, 0.01);
  EXPECT_EQ(m[17 + 128], 0);       // twin
  EXPECT_EQ(m[17 + 161], 4);       // relevance
  EXPECT_EQ(m[17 + 166], 3);       // n-step, the block's last field
  Hello modern_back;
  ASSERT_EQ(decode_hello(m, modern_back), DecodeError::ok);
  EXPECT_EQ(modern_back.parameters, modern.parameters);
  m[17 + 103] = 2;  // no such learner
  EXPECT_EQ(decode_hello(m, modern_back), DecodeError::malformed);
  // The cookie, exchange key, challenge and signature, at their offsets (PROTOCOL.md §4).
  Hello shaken = h;
  shaken.cookie.fill(0xc1);
  shaken.exchange_key.fill(0xe2);
  shaken.challenge.fill(0x3c);
  shaken.signature.fill(0x59);
  std::vector<std::uint8_t> q;
  encode_hello(shaken, q);
  for (std::size_t i = 0; i < 16; ++i) EXPECT_EQ(q[kHelloCookieOffset + i], 0xc1);
  for (std::size_t i = 0; i < 32; ++i) EXPECT_EQ(q[kHelloExchangeKeyOffset + i], 0xe2);
  for (std::size_t i = 0; i < 16; ++i) EXPECT_EQ(q[kHelloChallengeOffset + i], 0x3c);
  for (std::size_t i = kHelloSignedSize; i < kHelloSize; ++i) EXPECT_EQ(q[i], 0x59);
  EXPECT_EQ(kHelloChallengeOffset + 16, kHelloSignedSize);
  Hello shaken_back;
  ASSERT_EQ(decode_hello(q, shaken_back), DecodeError::ok);
  EXPECT_EQ(shaken_back.cookie, shaken.cookie);
  EXPECT_EQ(shaken_back.exchange_key, shaken.exchange_key);
  EXPECT_EQ(shaken_back.challenge, shaken.challenge);
  EXPECT_EQ(shaken_back.signature, shaken.signature);
  EXPECT_EQ(back.parameter_digest, parameter_digest(h.parameters));
  // The digest changes with any parameter.
  Hello other = h;
  other.parameters.gamma = 0.9;
  EXPECT_NE(parameter_digest(other.parameters), back.parameter_digest);
  other = h;
  other.parameters.wire_bound = 0.0;
  EXPECT_NE(parameter_digest(other.parameters), back.parameter_digest);
  other = h;
  other.parameters.seed = 5;  // a fleet's robots differ in seed only: one session
  EXPECT_EQ(parameter_digest(other.parameters), back.parameter_digest);
  for (std::size_t n = 0; n < p.size(); ++n) EXPECT_EQ(decode_hello(std::span(p).first(n), back), DecodeError::malformed);
  p.push_back(0);
  EXPECT_EQ(decode_hello(p, back), DecodeError::malformed);
  p.pop_back();
  auto refused = [&](std::size_t at, std::uint8_t value) {
    std::vector<std::uint8_t> changed = p;
    changed[at] = value;
    return decode_hello(changed, back);
  };
  EXPECT_EQ(refused(8, 2), DecodeError::malformed);   // no such role
  EXPECT_EQ(refused(0, 0), DecodeError::malformed);   // sizes must be non-zero... (state 7 -> 0)
  EXPECT_EQ(refused(40, 0xff), DecodeError::malformed);  // a parameter byte changed: digest fails
  // A valid digest over invalid parameters is still refused.
  Hello bad = h;
  bad.parameters.gamma = 1.5;
  encode_hello(bad, p);
  EXPECT_EQ(decode_hello(p, back), DecodeError::malformed);
  bad = h;
  bad.parameters.wire_bound = 1.5;  // beyond what a tanh output reaches
  encode_hello(bad, p);
  EXPECT_EQ(decode_hello(p, back), DecodeError::malformed);
}

// A fixed scaling's state block follows the signature (PROTOCOL.md §4); the
// digest, inside the signed bytes, covers it.
TEST(Messages, AFixedScalingsStateBlockTravelsInHello) {
  Hello h;
  h.state_size = 3;
  h.action_size = 1;
  h.parameters.scaling.mode = ScalingMode::fixed;
  h.parameters.scaling.reward_scale = 0.125;
  h.parameters.scaling.state_offset = {0.5, 0.0, -1.0};
  h.parameters.scaling.state_scale = {1.0, 2.0, 0.25};
  std::vector<std::uint8_t> p;
  encode_hello(h, p);
  ASSERT_EQ(p.size(), kHelloSize + 16 * 3);
  ASSERT_EQ(p.size(), hello_size(h.parameters, 3));
  double first_scale = 0.0;
  std::memcpy(&first_scale, p.data() + kHelloSize + 24, 8);
  EXPECT_EQ(first_scale, 1.0);
  Hello back;
  ASSERT_EQ(decode_hello(p, back), DecodeError::ok);
  EXPECT_EQ(back.parameters.scaling, h.parameters.scaling);
  EXPECT_EQ(back.parameter_digest, parameter_digest(h.parameters));
  Hello other = h;
  other.parameters.scaling.state_scale[2] = 0.5;
  EXPECT_NE(parameter_digest(other.parameters), back.parameter_digest);
  // The block changed without its digest, cut short, or with a scale of 0 and a matching digest: refused.
  auto q = p;
  q[kHelloSize + 24 + 7] ^= 0x01;
  EXPECT_EQ(decode_hello(q, back), DecodeError::malformed);
  EXPECT_EQ(decode_hello(std::span(p).first(p.size() - 8), back), DecodeError::malformed);
  other = h;
  other.parameters.scaling.state_scale[0] = 0.0;
  encode_hello(other, q);
  EXPECT_EQ(decode_hello(q, back), DecodeError::malformed);
  // Another mode carries no block, and a block after it is refused.
  other = h;
  other.parameters.scaling = {};
  other.parameters.scaling.mode = ScalingMode::online;
  encode_hello(other, q);
  EXPECT_EQ(q.size(), kHelloSize);
  ASSERT_EQ(decode_hello(q, back), DecodeError::ok);
  EXPECT_EQ(back.parameters.scaling.mode, ScalingMode::online);
  q.resize(q.size() + 48, 0);
  EXPECT_EQ(decode_hello(q, back), DecodeError::malformed);
}

TEST(Messages, ExperienceBatchRoundTripAndBounds) {
  const std::vector<double> s1{0.1, 0.2, 0.3}, a1{-0.5}, n1{0.4, 0.5, 0.6};
  const std::vector<double> s2{1.5, -2.5, 3.25}, a2{0.75};
  std::vector<std::uint8_t> p;
  ExperienceBatchWriter w;
  w.begin(p, 3, 1);
  w.add({s1, a1, n1, -0.25});
  w.add({s2, a2, {}, -1.0, true, false, true});
  ASSERT_EQ(w.count(), 2);
  ASSERT_EQ(p.size(), kBatchHeaderSize + 2 * experience_record_size(3, 1));
  ExperienceBatchView v;
  ASSERT_EQ(v.decode(p), DecodeError::ok);
  ASSERT_EQ(v.count(), 2);
  wirefit::ExperienceRecord e(3, 1);
  v.read(0, e);
  EXPECT_EQ(e.state, s1);
  EXPECT_EQ(e.action, a1);
  EXPECT_EQ(e.next_state, n1);
  EXPECT_EQ(e.reward, -0.25);
  EXPECT_FALSE(e.terminal || e.invalid || e.irrelevant);  // flags 0
  v.read(1, e);
  EXPECT_EQ(e.state, s2);
  EXPECT_TRUE(e.terminal && !e.invalid && e.irrelevant);  // flags kTerminal | kIrrelevant
  EXPECT_EQ(e.next_state, (std::vector<double>{0.0, 0.0, 0.0}));
  // Every truncation, one extra byte, unknown flags, zero sizes or count.
  for (std::size_t k = 0; k < p.size(); ++k) EXPECT_EQ(v.decode(std::span(p).first(k)), DecodeError::malformed) << k;
  auto longer = p;
  longer.push_back(0);
  EXPECT_EQ(v.decode(longer), DecodeError::malformed);
  auto bad = p;
  bad[kBatchHeaderSize] = 8;
  EXPECT_EQ(v.decode(bad), DecodeError::malformed);
  bad = p;
  bad[4] = 3;  // count says 3
  EXPECT_EQ(v.decode(bad), DecodeError::malformed);
  bad = p;
  bad[0] = 0;  // state size 0
  bad[1] = 0;
  EXPECT_EQ(v.decode(bad), DecodeError::malformed);
}

TEST(Messages, HeartbeatAndChunkBounds) {
  std::vector<std::uint8_t> p;
  encode_heartbeat({1, 2, 3}, p);
  Heartbeat h;
  ASSERT_EQ(decode_heartbeat(p, h), DecodeError::ok);
  EXPECT_EQ(h.experiences, 2u);
  EXPECT_TRUE(std::isnan(h.quality)) << "a quality not given is unknown";
  EXPECT_EQ(p.size(), 40u);
  encode_heartbeat({1, 2, 3, 4, 0.125}, p);
  ASSERT_EQ(decode_heartbeat(p, h), DecodeError::ok);
  EXPECT_EQ(h.durable, 4u);
  EXPECT_EQ(h.quality, 0.125);
  // The f64 is little-endian IEEE-754 at bytes 32..39 (PROTOCOL.md §1, §4): 0.125 is 0x3FC0000000000000.
  EXPECT_EQ(std::vector<std::uint8_t>(p.begin() + 32, p.end()), (std::vector<std::uint8_t>{0, 0, 0, 0, 0, 0, 0xc0, 0x3f}));
  EXPECT_EQ(decode_heartbeat(std::span(p).first(32), h), DecodeError::malformed) << "version 5's heartbeat";
  EXPECT_EQ(decode_heartbeat(std::span(p).first(23), h), DecodeError::malformed);
  const std::vector<std::uint8_t> bytes{1, 2, 3};
  encode_snapshot_chunk({9, 10, 3, 4, bytes}, p);
  SnapshotChunk c;
  ASSERT_EQ(decode_snapshot_chunk(p, c), DecodeError::ok);
  EXPECT_EQ(c.snapshot_id, 9u);
  EXPECT_EQ(c.index, 3);
  EXPECT_EQ(c.count, 4);
  EXPECT_EQ(c.bytes.size(), 3u);
  EXPECT_EQ(decode_snapshot_chunk(std::span(p).first(kChunkHeaderSize), c), DecodeError::malformed);
  encode_snapshot_chunk({9, 10, 4, 4, bytes}, p);  // index == count
  EXPECT_EQ(decode_snapshot_chunk(p, c), DecodeError::malformed);
  encode_snapshot_chunk({9, 2, 0, 1, bytes}, p);  // more bytes than the snapshot
  EXPECT_EQ(decode_snapshot_chunk(p, c), DecodeError::malformed);
}

std::vector<std::uint8_t> encoded_snapshot(std::uint64_t seed) {
  LearnerParameters p;
  p.seed = seed;
  Learner l(7, 2, p);
  return encode_snapshot(l.snapshot());
}

// COOKIE (PROTOCOL.md §4, version 10): the cookie at bytes 0..15, the echoed
// challenge at 16..31, nothing else; version 9's 16-byte COOKIE and any other
// size are malformed.
TEST(Messages, CookieCarriesTheChallengeItAnswers) {
  CookieAnswer a;
  for (std::size_t i = 0; i < a.cookie.size(); ++i) a.cookie[i] = static_cast<std::uint8_t>(i);
  for (std::size_t i = 0; i < a.challenge.size(); ++i) a.challenge[i] = static_cast<std::uint8_t>(0xa0 + i);
  std::vector<std::uint8_t> p;
  encode_cookie(a, p);
  ASSERT_EQ(p.size(), 32u);
  EXPECT_EQ(p[0], 0);
  EXPECT_EQ(p[15], 15);
  EXPECT_EQ(p[16], 0xa0);
  EXPECT_EQ(p[31], 0xaf);
  CookieAnswer back;
  ASSERT_EQ(decode_cookie(p, back), DecodeError::ok);
  EXPECT_EQ(back.cookie, a.cookie);
  EXPECT_EQ(back.challenge, a.challenge);
  EXPECT_EQ(decode_cookie(std::span(p).first(16), back), DecodeError::malformed) << "version 9's COOKIE";
  p.push_back(0);
  EXPECT_EQ(decode_cookie(p, back), DecodeError::malformed);
  EXPECT_EQ(decode_cookie({}, back), DecodeError::malformed);
}

TEST(Assembler, SplitSizesFollowTheRule) {
  const std::vector<std::uint8_t> nine(9, 1), ten(10, 1);
  auto c = split_snapshot(nine, 1, 4);  // 3 chunks of ceil(9/3) = 3
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0].bytes.size(), 3u);
  EXPECT_EQ(c[2].bytes.size(), 3u);
  c = split_snapshot(ten, 1, 4);  // 3 chunks: 4, 4, 2
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[2].bytes.size(), 2u);
}

TEST(Assembler, ReorderedDuplicatedAndLostChunks) {
  const auto snap = encoded_snapshot(1);
  auto chunks = split_snapshot(snap, 100, 97);
  ASSERT_GT(chunks.size(), 5u);
  Rng rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    SnapshotAssembler a;
    // Shuffle, duplicate some, drop one unless this is a complete trial.
    std::vector<SnapshotChunk> order = chunks;
    for (std::size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng.below(i)]);
    order.push_back(order[rng.below(order.size())]);
    const bool lose = trial % 2 == 1;
    if (lose) order.erase(order.begin() + static_cast<long>(rng.below(order.size())));
    int completes = 0;
    for (const auto& c : order) {
      if (a.add(c) == SnapshotAssembler::Result::complete) {
        ++completes;
        EXPECT_TRUE(std::equal(a.bytes().begin(), a.bytes().end(), snap.begin(), snap.end()));
      }
    }
    // A lost chunk whose duplicate survived still completes; otherwise nothing is handed out.
    std::vector<bool> seen(chunks.size());
    for (const auto& c : order) seen[c.index] = true;
    const bool all = std::all_of(seen.begin(), seen.end(), [](bool b) { return b; });
    EXPECT_EQ(completes, all ? 1 : 0) << trial;
    const auto distinct = static_cast<std::uint64_t>(std::count(seen.begin(), seen.end(), true));
    EXPECT_EQ(a.counters().duplicates, order.size() - distinct);
  }
}

// A completed snapshot the receiver refused (a bad signature, §8) is
// forgotten: ids compare with the last snapshot kept, so a forged high id
// does not make the real server's next snapshots stale.
TEST(Assembler, ARefusedSnapshotLeavesNoIdBehind) {
  const auto bytes = encoded_snapshot(1);
  const auto complete = [&](SnapshotAssembler& a, std::uint64_t id) {
    SnapshotAssembler::Result r = SnapshotAssembler::Result::incomplete;
    for (const auto& c : split_snapshot(bytes, id, 100)) r = a.add(c);
    return r;
  };
  SnapshotAssembler a;
  ASSERT_EQ(complete(a, 5), SnapshotAssembler::Result::complete);
  ASSERT_EQ(complete(a, ~std::uint64_t{0}), SnapshotAssembler::Result::complete);
  a.refuse();
  EXPECT_EQ(a.counters().refused, 1u);
  EXPECT_EQ(a.current_id(), 5u);
  EXPECT_EQ(a.add(split_snapshot(bytes, 4, 100)[0]), SnapshotAssembler::Result::stale);
  EXPECT_EQ(a.add(split_snapshot(bytes, 5, 100)[0]), SnapshotAssembler::Result::duplicate);  // the one kept
  EXPECT_EQ(complete(a, 6), SnapshotAssembler::Result::complete);
  a.refuse();  // refused as well: back to 5
  a.refuse();  // only the snapshot just completed is forgotten
  EXPECT_EQ(a.counters().refused, 1u + 1u);
  EXPECT_EQ(complete(a, 6), SnapshotAssembler::Result::complete);
  SnapshotAssembler first;  // nothing kept yet: after a refusal any id starts anew
  ASSERT_EQ(complete(first, 1000), SnapshotAssembler::Result::complete);
  first.refuse();
  EXPECT_EQ(complete(first, 1), SnapshotAssembler::Result::complete);
}

TEST(Assembler, MixedSnapshotsNeverCombine) {
  const auto old_snap = encoded_snapshot(1), new_snap = encoded_snapshot(2);
  ASSERT_EQ(old_snap.size(), new_snap.size());
  const auto old_chunks = split_snapshot(old_snap, 5, 100), new_chunks = split_snapshot(new_snap, 6, 100);
  SnapshotAssembler a;
  // Half of the old snapshot, then the new one interleaved with the rest of the old.
  for (std::size_t i = 0; i < old_chunks.size() / 2; ++i) a.add(old_chunks[i]);
  int completes = 0;
  for (std::size_t i = 0; i < new_chunks.size(); ++i) {
    if (a.add(new_chunks[i]) == SnapshotAssembler::Result::complete) {
      ++completes;
      EXPECT_TRUE(std::equal(a.bytes().begin(), a.bytes().end(), new_snap.begin(), new_snap.end()));
    }
    if (i + old_chunks.size() / 2 < old_chunks.size()) {
      EXPECT_EQ(a.add(old_chunks[i + old_chunks.size() / 2]), SnapshotAssembler::Result::stale);
    }
  }
  EXPECT_EQ(completes, 1);
  EXPECT_EQ(a.counters().abandoned, 1u);
  Snapshot decoded;
  EXPECT_EQ(decode_snapshot(a.bytes(), decoded), SnapshotError::ok);
  EXPECT_EQ(decoded.parameters.seed, 2u);
}

TEST(Assembler, InconsistentAndOversizeChunksAreRefused) {
  const auto snap = encoded_snapshot(1);
  auto chunks = split_snapshot(snap, 7, 200);
  SnapshotAssembler a;
  ASSERT_EQ(a.add(chunks[0]), SnapshotAssembler::Result::incomplete);
  SnapshotChunk wrong_total = chunks[1];
  wrong_total.total_size += 1;
  EXPECT_EQ(a.add(wrong_total), SnapshotAssembler::Result::inconsistent);
  SnapshotChunk wrong_length = chunks[1];
  wrong_length.bytes = wrong_length.bytes.first(wrong_length.bytes.size() - 1);
  EXPECT_EQ(a.add(wrong_length), SnapshotAssembler::Result::inconsistent);
  for (std::size_t i = 1; i < chunks.size(); ++i) a.add(chunks[i]);
  EXPECT_EQ(a.counters().completed, 1u);
  SnapshotAssembler small(100);
  SnapshotChunk big = chunks[0];
  big.snapshot_id = 8;
  EXPECT_EQ(small.add(big), SnapshotAssembler::Result::too_large);
  // A count that cannot fit the total (every chunk but the last would hold everything).
  const std::vector<std::uint8_t> two{1, 2};
  EXPECT_EQ(small.add({9, 2, 0, 3, std::span(two).first(1)}), SnapshotAssembler::Result::inconsistent);
}

// A client's assembler takes only snapshots of its own network's size
// (encoded_snapshot_size): a flood of chunks announcing newer ids of any
// other size neither abandons the snapshot being assembled nor allocates.
TEST(Assembler, AnExactSizeAssemblerIgnoresEveryOtherSize) {
  const auto snap = encoded_snapshot(1);
  LearnerParameters p;
  ASSERT_EQ(snap.size(), encoded_snapshot_size(learner_shape(7, 2, p).parameter_count(), 7));
  auto a = SnapshotAssembler::exactly(snap.size());
  const auto chunks = split_snapshot(snap, 7, 200);
  ASSERT_GT(chunks.size(), 2u);
  ASSERT_EQ(a.add(chunks[0]), SnapshotAssembler::Result::incomplete);
  std::vector<std::uint8_t> other(snap.size() + 8, 0);
  for (std::uint64_t id = 8; id < 1008; ++id) {
    const auto flood = split_snapshot(other, id, 200);
    EXPECT_EQ(a.add(flood[0]), SnapshotAssembler::Result::wrong_size);
  }
  for (std::size_t i = 1; i < chunks.size(); ++i) a.add(chunks[i]);
  EXPECT_EQ(a.counters().completed, 1u);
  EXPECT_EQ(a.counters().abandoned, 0u);
  EXPECT_EQ(a.counters().wrong_size, 1000u);
  EXPECT_TRUE(std::equal(a.bytes().begin(), a.bytes().end(), snap.begin(), snap.end()));
}

}  // namespace
}  // namespace wirefit::proto
