#include "wirefit/common/snapshot.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>

#include "wirefit/common/byte_io.hpp"

namespace wirefit {
namespace {

// proto/SNAPSHOT.md: magic, version, body length, then the body, then CRC-32.
constexpr std::array<std::uint8_t, 8> kMagic = {'W', 'F', 'N', 'N', 'S', 'N', 'A', 'P'};
constexpr std::size_t kHeaderSize = 16;
constexpr std::size_t kFixedBodySizeV1 = 112;
constexpr std::size_t kFixedBodySize = 128;  // version 2: wire bound, two flags, six reserved bytes
constexpr std::size_t kCrcSize = 4;
// Bounds a decoder accepts; far above any network the learner can train in real time.
constexpr std::uint32_t kMaxDimension = 1u << 16;
constexpr std::uint64_t kMaxWeights = 1ull << 26;

}  // namespace

std::string_view to_string(SnapshotError error) noexcept {
  switch (error) {
    case SnapshotError::ok: return "ok";
    case SnapshotError::truncated: return "truncated";
    case SnapshotError::bad_magic: return "bad_magic";
    case SnapshotError::unsupported_version: return "unsupported_version";
    case SnapshotError::length_mismatch: return "length_mismatch";
    case SnapshotError::checksum_mismatch: return "checksum_mismatch";
    case SnapshotError::malformed: return "malformed";
    case SnapshotError::wrong_shape: return "wrong_shape";
    case SnapshotError::io_error: return "io_error";
  }
  return "unknown";
}

std::uint64_t Snapshot::expected_weight_count() const noexcept {
  const std::uint64_t h = hidden, i = state_size, o = outputs();
  return h * i + h + o * h + o;
}

std::size_t encoded_snapshot_size(std::size_t weights) noexcept {
  return kHeaderSize + kFixedBodySize + 8 * weights + kCrcSize;
}

std::vector<std::uint8_t> encode_snapshot(const Snapshot& s) {
  std::vector<std::uint8_t> out;
  out.reserve(encoded_snapshot_size(s.weights.size()));
  ByteWriter w(out);
  w.bytes(kMagic);
  w.u32(snapshot_format_version);
  w.u32(static_cast<std::uint32_t>(kFixedBodySize + 8 * s.weights.size()));
  w.u32(s.state_size);
  w.u32(s.action_size);
  w.u32(s.hidden);
  w.u32(s.wires);
  w.f64(s.advantage_k);
  w.f64(s.gamma);
  w.f64(s.alpha);
  w.f64(s.smoothing);
  w.f64(s.epsilon);
  w.u32(s.thinks);
  w.u8(s.reward_transform);
  w.u8(s.derivatives);
  w.u8(s.fast_tanh);
  w.u8(0);  // reserved
  w.u64(s.seed);
  w.u64(s.snapshot_id);
  w.u64(s.experiences);
  w.u64(s.replays);
  w.u64(s.divergence_resets);
  w.f64(s.wire_bound);
  w.u8(s.train_newest);
  w.u8(s.rate_counts_bias);
  for (int i = 0; i < 6; ++i) w.u8(0);  // reserved
  w.u64(s.weights.size());
  for (double v : s.weights) w.f64(v);
  w.u32(crc32_of(out));
  return out;
}

SnapshotError decode_snapshot(std::span<const std::uint8_t> bytes, Snapshot& out) {
  if (bytes.size() < kMagic.size()) return SnapshotError::truncated;
  if (!std::equal(kMagic.begin(), kMagic.end(), bytes.begin())) return SnapshotError::bad_magic;
  if (bytes.size() < kHeaderSize) return SnapshotError::truncated;
  ByteReader header(bytes.subspan(kMagic.size(), kHeaderSize - kMagic.size()));
  const std::uint32_t version = header.u32();
  const std::uint64_t body_length = header.u32();
  if (version != 1 && version != snapshot_format_version) return SnapshotError::unsupported_version;
  const std::size_t fixed = version == 1 ? kFixedBodySizeV1 : kFixedBodySize;
  const std::uint64_t total = kHeaderSize + body_length + kCrcSize;
  if (bytes.size() < total) return SnapshotError::truncated;
  if (bytes.size() > total) return SnapshotError::length_mismatch;
  ByteReader crc_reader(bytes.subspan(total - kCrcSize));
  if (crc32_of(bytes.first(total - kCrcSize)) != crc_reader.u32()) {
    return SnapshotError::checksum_mismatch;
  }
  if (body_length < fixed) return SnapshotError::malformed;

  Snapshot s;
  ByteReader r(bytes.subspan(kHeaderSize, body_length));
  s.state_size = r.u32();
  s.action_size = r.u32();
  s.hidden = r.u32();
  s.wires = r.u32();
  s.advantage_k = r.f64();
  s.gamma = r.f64();
  s.alpha = r.f64();
  s.smoothing = r.f64();
  s.epsilon = r.f64();
  s.thinks = r.u32();
  s.reward_transform = r.u8();
  s.derivatives = r.u8();
  s.fast_tanh = r.u8();
  r.u8();  // reserved
  s.seed = r.u64();
  s.snapshot_id = r.u64();
  s.experiences = r.u64();
  s.replays = r.u64();
  s.divergence_resets = r.u64();
  bool reserved_zero = true;
  if (version >= 2) {
    s.wire_bound = r.f64();
    s.train_newest = r.u8();
    s.rate_counts_bias = r.u8();
    for (int i = 0; i < 6; ++i) reserved_zero = r.u8() == 0 && reserved_zero;
  }
  const std::uint64_t count = r.u64();

  for (std::uint32_t d : {s.state_size, s.action_size, s.hidden, s.wires}) {
    if (d == 0 || d > kMaxDimension) return SnapshotError::malformed;
  }
  if (count > kMaxWeights || count != s.expected_weight_count() ||
      body_length != fixed + 8 * count) {
    return SnapshotError::malformed;
  }
  for (double v : {s.advantage_k, s.gamma, s.alpha, s.smoothing, s.epsilon}) {
    if (!std::isfinite(v)) return SnapshotError::malformed;
  }
  if (s.derivatives > 2 || s.reward_transform > 1 || s.fast_tanh > 1 || s.train_newest > 1 ||
      s.rate_counts_bias > 1 || !reserved_zero || !(s.wire_bound >= 0.0 && s.wire_bound <= 1.0)) {
    return SnapshotError::malformed;
  }
  s.weights.resize(count);
  for (auto& v : s.weights) {
    v = r.f64();
    if (!std::isfinite(v)) return SnapshotError::malformed;
  }
  if (!r.ok()) return SnapshotError::malformed;
  out = std::move(s);
  return SnapshotError::ok;
}

SnapshotError save_snapshot(const std::string& path, const Snapshot& snapshot) {
  const std::vector<std::uint8_t> bytes = encode_snapshot(snapshot);
  const std::string temporary = path + ".tmp";
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return SnapshotError::io_error;
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n <= 0) {
      ::close(fd);
      ::unlink(temporary.c_str());
      return SnapshotError::io_error;
    }
    written += static_cast<std::size_t>(n);
  }
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (!synced || ::rename(temporary.c_str(), path.c_str()) != 0) {
    ::unlink(temporary.c_str());
    return SnapshotError::io_error;
  }
  return SnapshotError::ok;
}

SnapshotError load_snapshot(const std::string& path, Snapshot& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return SnapshotError::io_error;
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
  if (in.bad()) return SnapshotError::io_error;
  return decode_snapshot(bytes, out);
}

}  // namespace wirefit
