#pragma once
/// @file
/// Explicit little-endian encoding of integers and IEEE-754 doubles, shared by
/// the snapshot format and the wire protocol. No struct casts: each field is
/// written byte by byte, so the format does not depend on the host.

#include <bit>
#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

namespace wirefit {

/// Appends little-endian fields to a byte vector.
class ByteWriter {
 public:
  explicit ByteWriter(std::vector<std::uint8_t>& out) : out_(out) {}
  void u8(std::uint8_t v) { out_.push_back(v); }
  void u16(std::uint16_t v) { put(v, 2); }
  void u32(std::uint32_t v) { put(v, 4); }
  void u64(std::uint64_t v) { put(v, 8); }
  void f64(double v) { put(std::bit_cast<std::uint64_t>(v), 8); }
  void bytes(std::span<const std::uint8_t> b) {
    for (std::uint8_t v : b) out_.push_back(v);
  }
  std::size_t size() const noexcept { return out_.size(); }

 private:
  void put(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  std::vector<std::uint8_t>& out_;
};

/// Reads little-endian fields from a byte span; every read is bounds-checked
/// and a failed read sets `ok()` to false and yields zero. Allocates nothing.
class ByteReader {
 public:
  explicit ByteReader(std::span<const std::uint8_t> in) noexcept : in_(in) {}
  std::uint8_t u8() noexcept { return static_cast<std::uint8_t>(get(1)); }
  std::uint16_t u16() noexcept { return static_cast<std::uint16_t>(get(2)); }
  std::uint32_t u32() noexcept { return static_cast<std::uint32_t>(get(4)); }
  std::uint64_t u64() noexcept { return get(8); }
  double f64() noexcept { return std::bit_cast<double>(get(8)); }
  /// The next n bytes (empty and not ok if fewer remain).
  std::span<const std::uint8_t> bytes(std::size_t n) noexcept {
    if (!ok_ || in_.size() - pos_ < n) {
      ok_ = false;
      return {};
    }
    auto s = in_.subspan(pos_, n);
    pos_ += n;
    return s;
  }
  bool ok() const noexcept { return ok_; }
  std::size_t position() const noexcept { return pos_; }
  std::size_t remaining() const noexcept { return in_.size() - pos_; }

 private:
  std::uint64_t get(int n) noexcept {
    if (!ok_ || in_.size() - pos_ < static_cast<std::size_t>(n)) {
      ok_ = false;
      return 0;
    }
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(in_[pos_ + i]) << (8 * i);
    pos_ += static_cast<std::size_t>(n);
    return v;
  }
  std::span<const std::uint8_t> in_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

/// zlib CRC-32 (IEEE 802.3 polynomial) of a byte span.
std::uint32_t crc32_of(std::span<const std::uint8_t> bytes) noexcept;
/// The CRC-32 of the bytes that gave `crc` followed by `more`.
std::uint32_t crc32_continue(std::uint32_t crc, std::span<const std::uint8_t> more) noexcept;

}  // namespace wirefit
