#pragma once
/// @file
/// `HOST:PORT`, as users write the HTTP port and the part of a `udp://`
/// address after the scheme (wirefit/link/url.hpp).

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

}  // namespace wirefit::proto
