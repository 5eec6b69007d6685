#pragma once
// PROTOCOL.md §8: a server creates nothing and sends nothing larger than a 16-byte cookie until a
// sender shows it receives at its address. A cookie binds the sender's address, its id and the
// session under a secret of this instance (a stateless cookie, as WireGuard's cookie reply);
// secrets change every two minutes and the previous one is still taken.

#include <array>
#include <cstdint>

#include "wirefit/common/clock.hpp"
#include "wirefit/link/link.hpp"
#include "wirefit/proto/auth.hpp"
#include "wirefit/proto/datagram.hpp"

namespace wirefit::server {

/// A datagram's source as bytes: the link, then its address there (an IP address, 16 bytes with
/// IPv4 in the first 4, and port, little-endian; a bus peer's id). What the rate limiter counts by.
std::array<std::uint8_t, 19> source_bytes(const link::Address& from) noexcept;

class Cookies {
 public:
  /// The cookie for this source, session and sender under the current secret.
  proto::Cookie issue(const link::Address& from, std::uint32_t session, std::uint32_t sender) const;
  /// Whether `cookie` is the one under the current or the previous secret.
  bool valid(const proto::Cookie& cookie, const link::Address& from, std::uint32_t session,
             std::uint32_t sender) const;
  /// A new secret when the current one is two minutes old (`now_ns`: steady_ns).
  void rotate(std::int64_t now_ns);

 private:
  proto::Cookie of(const proto::Key& secret, const link::Address& from, std::uint32_t session,
                   std::uint32_t sender) const;
  std::array<proto::Key, 2> secrets_{proto::random_key(), proto::random_key()};  // current, previous
  std::int64_t rotated_ns_ = steady_ns();
};

}  // namespace wirefit::server
