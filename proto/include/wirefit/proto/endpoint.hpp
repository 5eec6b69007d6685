#pragma once
/// @file
/// Addresses as users write them: `udp://HOST:PORT` for the UDP transport,
/// `HOST:PORT` for listening sockets and the HTTP port.

#include <cstdint>
#include <string>
#include <string_view>

namespace wirefit::proto {

struct Endpoint {
  std::string host;
  std::uint16_t port = 0;
};

/// Parse `HOST:PORT` (a numeric IPv4 host or a name, `localhost` taken as
/// 127.0.0.1; port 0..65535, 0 = any free port). Returns an empty string on
/// success, else what is wrong.
std::string parse_host_port(std::string_view text, Endpoint& out);

/// Parse `udp://HOST:PORT`. Returns an empty string on success, else what is wrong.
std::string parse_udp_url(std::string_view text, Endpoint& out);

/// Parse a UDP listening address: `udp://HOST:PORT` or `HOST:PORT`.
std::string parse_udp_address(std::string_view text, Endpoint& out);

}  // namespace wirefit::proto
