#include "wirefit/proto/endpoint.hpp"

#include <charconv>

namespace wirefit::proto {
namespace {

// "'TEXT' WHY" (appended rather than `+`, which GCC 12 misreports under -Wrestrict).
std::string refusal(std::string_view text, std::string_view why) {
  return std::string("'").append(text).append("' ").append(why);
}

}  // namespace

std::string parse_host_port(std::string_view text, Endpoint& out) {
  const auto colon = text.rfind(':');
  if (colon == std::string_view::npos || colon == 0) {
    return refusal(text, "is not HOST:PORT");
  }
  const std::string_view port = text.substr(colon + 1);
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (port.empty() || ec != std::errc() || end != port.data() + port.size() || value > 65535) {
    return refusal(port, "is not a port (0..65535)");
  }
  const std::string_view host = text.substr(0, colon);
  out.host = std::string(host == "localhost" ? std::string_view("127.0.0.1") : host);
  out.port = static_cast<std::uint16_t>(value);
  return {};
}

}  // namespace wirefit::proto
