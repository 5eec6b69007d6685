#include "wirefit/proto/endpoint.hpp"

#include <charconv>

namespace wirefit::proto {

std::string parse_host_port(std::string_view text, Endpoint& out) {
  const auto colon = text.rfind(':');
  if (colon == std::string_view::npos || colon == 0) {
    return "'" + std::string(text) + "' is not HOST:PORT";
  }
  const std::string_view port = text.substr(colon + 1);
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (port.empty() || ec != std::errc() || end != port.data() + port.size() || value > 65535) {
    return "'" + std::string(port) + "' is not a port (0..65535)";
  }
  out.host = std::string(text.substr(0, colon));
  out.port = static_cast<std::uint16_t>(value);
  return {};
}

std::string parse_udp_url(std::string_view text, Endpoint& out) {
  constexpr std::string_view scheme = "udp://";
  if (text.substr(0, scheme.size()) != scheme) {
    return "'" + std::string(text) + "' is not udp://HOST:PORT";
  }
  return parse_host_port(text.substr(scheme.size()), out);
}

}  // namespace wirefit::proto
