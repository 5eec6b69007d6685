#pragma once
/// @file
/// Why a receiver refused a datagram (PROTOCOL.md), in a header of its own
/// so that the client's public header needs nothing of the wire format.

#include <cstdint>
#include <string_view>

namespace wirefit::proto {

/// Why a datagram or payload was refused. Values are stable: they label
/// metrics (`wirefit_datagrams_rejected_total{reason=…}`).
enum class DecodeError : std::uint8_t {
  ok = 0,
  truncated = 1,            ///< shorter than header and trailer
  oversize = 2,             ///< longer than the configured limit
  bad_magic = 3,
  length_mismatch = 4,      ///< the payload length field disagrees with the datagram size
  checksum_mismatch = 5,
  unsupported_version = 6,
  unknown_type = 7,
  bad_flags = 8,            ///< reserved header flags set
  malformed = 9,            ///< the payload does not match its message type
  unknown_session = 10,     ///< (receiver side) no such session
  wrong_shape = 11,         ///< (receiver side) sizes disagree with the session
  not_admitted = 12,        ///< (receiver side) the sender has sent no HELLO for the session from this address
  unauthenticated = 13,     ///< (receiver side) no tag, and the receiver requires one
  bad_tag = 14,             ///< (receiver side) the tag is not the datagram's under the session's key (or no key)
  replayed = 15,            ///< (receiver side) the sender's sequence number was seen already or is too old
  rate_limited = 16,        ///< (receiver side) its source sent beyond its rate (checked first)
  sender_in_use = 17,       ///< (server side) a HELLO for a sender id a live client at another address has
};
inline constexpr int decode_error_count = 18;
std::string_view to_string(DecodeError e) noexcept;

}  // namespace wirefit::proto
