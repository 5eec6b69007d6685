#include "transport.hpp"

#include <stdexcept>

namespace wirefit {

std::string server_urls(std::span<const std::string> servers, std::vector<link::Url>& out) {
  std::vector<link::Url> urls;
  for (const std::string& text : servers) {
    link::Url url;
    if (std::string problem = link::parse_url(text, url); !problem.empty()) return "server " + problem;
    if (!urls.empty() && url.scheme != urls.front().scheme) {
      return "servers '" + servers.front() + "' and '" + text + "' use two transports; a client uses one";
    }
    urls.push_back(std::move(url));
  }
  if (urls.empty()) return "no server given";
  if (urls.front().scheme != link::Scheme::udp && urls.size() != 1) {
    return std::string("a client joins one ") + link::scheme_name(urls.front().scheme) +
           ":// partition, and finds its servers there";
  }
  out = std::move(urls);
  return {};
}

std::unique_ptr<Transport> make_transport(const ClientOptions& options, std::uint32_t client_id) {
  std::vector<link::Url> servers;
  if (const std::string problem = server_urls(options.servers, servers); !problem.empty()) {
    throw std::invalid_argument(problem);
  }
  return make_datagram_transport(options, client_id, servers);
}

}  // namespace wirefit
