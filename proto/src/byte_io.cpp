#include "wirefit/proto/byte_io.hpp"

#include <zlib.h>

namespace wirefit {

std::uint32_t crc32_of(std::span<const std::uint8_t> bytes) noexcept {
  return static_cast<std::uint32_t>(
      ::crc32(::crc32(0L, Z_NULL, 0), bytes.data(), static_cast<uInt>(bytes.size())));
}

std::uint32_t crc32_continue(std::uint32_t crc, std::span<const std::uint8_t> more) noexcept {
  return static_cast<std::uint32_t>(::crc32(crc, more.data(), static_cast<uInt>(more.size())));
}

}  // namespace wirefit
