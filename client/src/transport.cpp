#include "transport.hpp"

#include <stdexcept>
#include <string_view>

namespace wirefit {

std::string transport_scheme(std::span<const std::string> servers, TransportScheme& out) {
  std::string_view chosen;
  for (const std::string& url : servers) {
    const std::size_t end = url.find("://");
    if (end == std::string::npos) return "server '" + url + "' is not SCHEME://ADDRESS (udp://HOST:PORT)";
    const std::string_view scheme = std::string_view(url).substr(0, end);
    if (scheme != "udp" && scheme != "dds" && scheme != "mem") {
      return "server '" + url + "': unknown scheme '" + std::string(scheme) + "' (udp://, dds:// or mem://)";
    }
    if (!chosen.empty() && scheme != chosen) {
      return "servers '" + servers.front() + "' and '" + url + "' use two transports; a client uses one";
    }
    chosen = scheme;
  }
  if (chosen.empty()) return "no server given";
  out = chosen == "udp" ? TransportScheme::udp : chosen == "dds" ? TransportScheme::dds : TransportScheme::mem;
  return {};
}

std::unique_ptr<Transport> make_transport(const ClientOptions& options, std::uint32_t client_id) {
  TransportScheme scheme{};
  if (const std::string problem = transport_scheme(options.servers, scheme); !problem.empty()) {
    throw std::invalid_argument(problem);
  }
  return make_datagram_transport(options, client_id, scheme);
}

}  // namespace wirefit
