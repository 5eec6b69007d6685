// The link an address names (wirefit/link/url.hpp). Apart from the parsing in url.cpp, which
// needs no DDS: this one reaches make_dds_link, which Cyclone DDS provides in this tree's
// programs (dds_direct.cpp) and the installed client library loads on demand (dds_loader.cpp).

#include "wirefit/link/url.hpp"

namespace wirefit::link {

std::unique_ptr<Link> open_link(boost::asio::io_context& io, const Url& url, bool bound, int receive_buffer) {
  switch (url.scheme) {
    case Scheme::udp:
      return bound ? make_udp_link(io, url.host, url.port, receive_buffer) : make_udp_link(io, "0.0.0.0", 0, receive_buffer);
    case Scheme::dds: return make_dds_link(io, url.text());
    case Scheme::mem: return make_memory_link(io, url.bus);
  }
  return nullptr;
}

}  // namespace wirefit::link
