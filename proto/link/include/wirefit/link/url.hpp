#pragma once
/// @file
/// A link's address as users write it, one type for every program and
/// library: `udp://HOST:PORT`, `dds://DOMAIN/PARTITION` (PROTOCOL.md §9) or
/// `mem://NAME` (the in-process bus of tests). Each scheme's text is parsed
/// here and nowhere else, and `open_link` makes the link an address names,
/// so a caller never tests a scheme's prefix itself. Parsing needs no DDS.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "wirefit/link/link.hpp"

namespace wirefit::link {

enum class Scheme : std::uint8_t { udp, dds, mem };
const char* scheme_name(Scheme s) noexcept;  ///< "udp", "dds", "mem"

/// The largest DDS domain whose RTPS ports fit in 16 bits with the default
/// port mapping (DDSI-RTPS 9.6.1.1: 7400 + 250 d + ... < 65536).
inline constexpr std::uint32_t kMaxDdsDomain = 232;

struct Url {
  Scheme scheme = Scheme::udp;
  std::string host;          ///< udp: a numeric IPv4 host or a name (`localhost` is 127.0.0.1)
  std::uint16_t port = 0;    ///< udp: 0 picks a free port where one is bound
  std::uint32_t domain = 0;  ///< dds: 0..kMaxDdsDomain
  std::string partition;     ///< dds: 1..64 of [A-Za-z0-9_.-], no wildcard
  std::string bus;           ///< mem: the bus's name
  /// The address in its canonical form, scheme included.
  std::string text() const;
  bool operator==(const Url&) const = default;
};

/// Parse one address. Without a scheme, `implied` is taken when given (a
/// server's `--listen HOST:PORT`, `--dds DOMAIN/PARTITION`); otherwise the
/// scheme is required. Empty when it is one, otherwise why not.
std::string parse_url(std::string_view text, Url& out, std::optional<Scheme> implied = std::nullopt);

/// Parse a comma-separated list (each entry as `parse_url`); empty entries
/// are refused, and so is an empty list.
std::string parse_url_list(std::string_view text, std::vector<Url>& out,
                           std::optional<Scheme> implied = std::nullopt);

/// The link `url` names, on `io`: a UDP socket bound to HOST:PORT (`bound`)
/// or to any free port (a client's), with a receive buffer of
/// `receive_buffer` bytes; the DDS partition; the bus. Throws as the link's
/// maker does (link.hpp).
std::unique_ptr<Link> open_link(boost::asio::io_context& io, const Url& url, bool bound, int receive_buffer);

}  // namespace wirefit::link
