// make_dds_link where Cyclone DDS is linked in: this tree's programs and
// tests (the installed client library loads it instead, client/src/dds_loader.cpp).
#include "wirefit/link/link.hpp"

namespace wirefit::link {

std::unique_ptr<Link> make_dds_link(boost::asio::io_context& io, const std::string& url) {
  return open_dds_link(io, url);
}

}  // namespace wirefit::link
