// Snapshots: bit-exact round trips and one distinct error per damage class.
#include "wirefit/common/snapshot.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "wirefit/common/byte_io.hpp"
#include "wirefit/common/learner.hpp"

namespace wirefit {
namespace {

Snapshot trained_snapshot() {
  LearnerParameters p;
  p.hidden = 6;
  p.wires = 4;
  Learner l(3, 2, p);
  const std::vector<double> s = {0.1, 0.2, 0.3}, a = {0.5, -0.5}, n = {0.0, 0.1, 0.2};
  EXPECT_EQ(l.learn({s, a, n, -0.3}), Status::ok);
  l.think(25);
  return l.snapshot();
}

// Re-seal a modified encoding with a correct CRC, to reach the checks behind it.
void reseal(std::vector<std::uint8_t>& bytes) {
  const std::uint32_t crc = crc32_of(std::span(bytes).first(bytes.size() - 4));
  for (int i = 0; i < 4; ++i) bytes[bytes.size() - 4 + i] = static_cast<std::uint8_t>(crc >> (8 * i));
}

TEST(Snapshot, RoundTripIsBitExact) {
  const Snapshot s = trained_snapshot();
  const auto bytes = encode_snapshot(s);
  EXPECT_EQ(bytes.size(), 16 + 128 + 8 * s.weights.size() + 4);
  Snapshot d;
  ASSERT_EQ(decode_snapshot(bytes, d), SnapshotError::ok);
  EXPECT_EQ(d, s);
  EXPECT_EQ(std::memcmp(d.weights.data(), s.weights.data(), 8 * s.weights.size()), 0);
  EXPECT_EQ(encode_snapshot(d), bytes);

  // Restoring into a fresh learner of the same shape reproduces the weights bit for bit.
  LearnerParameters p;
  p.hidden = 6;
  p.wires = 4;
  p.seed = 999;
  Learner other(3, 2, p);
  ASSERT_EQ(other.restore(d), SnapshotError::ok);
  EXPECT_EQ(other.snapshot().weights, s.weights);
  EXPECT_EQ(other.counters().replays, s.replays);
}

// The documented layout (proto/SNAPSHOT.md), read field by field without our decoder.
TEST(Snapshot, LayoutMatchesTheSpecification) {
  const Snapshot s = trained_snapshot();
  const auto b = encode_snapshot(s);
  EXPECT_EQ(std::string(b.begin(), b.begin() + 8), "WFNNSNAP");
  auto u32 = [&](std::size_t at) {
    return static_cast<std::uint32_t>(b[at] | b[at + 1] << 8 | b[at + 2] << 16 |
                                      static_cast<std::uint32_t>(b[at + 3]) << 24);
  };
  EXPECT_EQ(u32(8), 2u);                                   // version
  EXPECT_EQ(u32(12), 128 + 8 * s.weights.size());          // body length
  EXPECT_EQ(u32(16), 3u);                                  // state size
  EXPECT_EQ(u32(20), 2u);                                  // action size
  EXPECT_EQ(u32(24), 6u);                                  // hidden
  EXPECT_EQ(u32(28), 4u);                                  // wires
  double k = 0.0;
  std::uint64_t raw = 0;
  for (int i = 0; i < 8; ++i) raw |= static_cast<std::uint64_t>(b[32 + i]) << (8 * i);
  std::memcpy(&k, &raw, 8);
  EXPECT_EQ(k, 0.2);                                       // advantage k
  EXPECT_EQ(u32(72), 200u);                                // thinks
  raw = 0;
  for (int i = 0; i < 8; ++i) raw |= static_cast<std::uint64_t>(b[120 + i]) << (8 * i);
  double bound = 0.0;
  std::memcpy(&bound, &raw, 8);
  EXPECT_EQ(bound, 0.9);                                   // wire bound
  EXPECT_EQ(b[128], 0);                                    // train newest
  EXPECT_EQ(b[129], 0);                                    // rate counts bias
  for (int i = 130; i < 136; ++i) EXPECT_EQ(b[i], 0) << i;  // reserved
  raw = 0;
  for (int i = 0; i < 8; ++i) raw |= static_cast<std::uint64_t>(b[136 + i]) << (8 * i);
  EXPECT_EQ(raw, s.weights.size());                        // weight count
  EXPECT_EQ(u32(b.size() - 4), crc32_of(std::span(b).first(b.size() - 4)));
}

// Version 1 (no wire bound, no flags) is still read: its learner had
// unbounded targets, so the bound reads as 0.
TEST(Snapshot, AVersionOneSnapshotIsStillRead) {
  const Snapshot s = trained_snapshot();
  const auto v2 = encode_snapshot(s);
  std::vector<std::uint8_t> v1(v2.begin(), v2.begin() + 136 - 16);  // header and body up to the resets
  v1[8] = 1;                                                         // version 1
  const std::uint32_t body = static_cast<std::uint32_t>(112 + 8 * s.weights.size());
  for (int i = 0; i < 4; ++i) v1[12 + i] = static_cast<std::uint8_t>(body >> (8 * i));
  v1.insert(v1.end(), v2.begin() + 136, v2.end());  // weight count, weights, CRC (resealed)
  reseal(v1);
  Snapshot d;
  ASSERT_EQ(decode_snapshot(v1, d), SnapshotError::ok);
  EXPECT_EQ(d.weights, s.weights);
  EXPECT_EQ(d.replays, s.replays);
  EXPECT_EQ(d.wire_bound, 0.0);
  EXPECT_EQ(parameters_of(d).wire_bound, 0.0);
  EXPECT_FALSE(parameters_of(d).train_newest);
}

TEST(Snapshot, EveryTruncationIsReportedAsTruncated) {
  const auto bytes = encode_snapshot(trained_snapshot());
  Snapshot out;
  out.hidden = 77;  // sentinel: must stay untouched
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    EXPECT_EQ(decode_snapshot(std::span(bytes).first(n), out), SnapshotError::truncated) << n;
  }
  EXPECT_EQ(out.hidden, 77u);
}

TEST(Snapshot, EachDamageClassHasItsOwnError) {
  const auto good = encode_snapshot(trained_snapshot());
  Snapshot out;

  auto bad_magic = good;
  bad_magic[0] = 'X';
  EXPECT_EQ(decode_snapshot(bad_magic, out), SnapshotError::bad_magic);

  auto version = good;
  version[8] = 3;
  EXPECT_EQ(decode_snapshot(version, out), SnapshotError::unsupported_version);

  auto longer = good;
  longer.push_back(0);
  EXPECT_EQ(decode_snapshot(longer, out), SnapshotError::length_mismatch);

  // A single flipped bit anywhere after the header is caught by the CRC.
  for (std::size_t byte = 16; byte < good.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      auto flipped = good;
      flipped[byte] ^= static_cast<std::uint8_t>(1u << bit);
      ASSERT_EQ(decode_snapshot(flipped, out), SnapshotError::checksum_mismatch) << byte << ":" << bit;
    }
  }

  // A consistent CRC over inconsistent fields: malformed.
  auto wrong_count = good;
  wrong_count[16] = 4;  // state size 4 no longer matches the weight count
  reseal(wrong_count);
  EXPECT_EQ(decode_snapshot(wrong_count, out), SnapshotError::malformed);
  auto nan_weight = good;
  for (int i = 0; i < 8; ++i) nan_weight[144 + i] = 0xff;  // first weight: NaN
  reseal(nan_weight);
  EXPECT_EQ(decode_snapshot(nan_weight, out), SnapshotError::malformed);
  auto big_bound = good;
  big_bound[127] = 0x40;  // wire bound 2.0-ish: outside [0, 1]
  reseal(big_bound);
  EXPECT_EQ(decode_snapshot(big_bound, out), SnapshotError::malformed);
  for (std::size_t at : {128, 129, 130, 135}) {  // flags above 1, reserved bytes non-zero
    auto flag = good;
    flag[at] = 2;
    reseal(flag);
    EXPECT_EQ(decode_snapshot(flag, out), SnapshotError::malformed) << at;
  }

  // Valid, but another network's shape.
  Snapshot decoded;
  ASSERT_EQ(decode_snapshot(good, decoded), SnapshotError::ok);
  Learner other(3, 2);  // default hidden 10, wires 9
  const auto before = std::vector<double>(other.network().parameters().begin(),
                                          other.network().parameters().end());
  EXPECT_EQ(other.restore(decoded), SnapshotError::wrong_shape);
  EXPECT_TRUE(std::equal(before.begin(), before.end(), other.network().parameters().begin()));
}

TEST(Snapshot, FilesAreWrittenAtomicallyAndReadBack) {
  const auto dir = std::filesystem::temp_directory_path() / ("wirefit-snap-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "net.wfs").string();
  const Snapshot s = trained_snapshot();
  ASSERT_EQ(save_snapshot(path, s), SnapshotError::ok);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  Snapshot back;
  ASSERT_EQ(load_snapshot(path, back), SnapshotError::ok);
  EXPECT_EQ(back, s);
  EXPECT_EQ(load_snapshot((dir / "missing").string(), back), SnapshotError::io_error);
  EXPECT_EQ(save_snapshot((dir / "no" / "such" / "dir").string(), s), SnapshotError::io_error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wirefit
