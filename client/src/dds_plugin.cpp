// libwirefit-dds.so: the Cyclone DDS link, loaded by the installed client
// library the first time a dds:// address is used (dds_loader.cpp). Its one
// entry point speaks C, so that nothing but a pointer and a message crosses
// the boundary: the error kind and message of open_dds_link's exceptions.
#include <cstddef>
#include <cstdio>
#include <exception>
#include <stdexcept>

#include "wirefit/link/link.hpp"

/// Returns the link, or null with `kind` 1 for a bad address
/// (std::invalid_argument), 2 when DDS refuses, and the message in `message`.
extern "C" wirefit::link::Link* wirefit_dds_link_open(boost::asio::io_context* io, const char* url, int* kind,
                                                      char* message, std::size_t capacity) {
  try {
    return wirefit::link::open_dds_link(*io, url).release();
  } catch (const std::invalid_argument& e) {
    *kind = 1;
    std::snprintf(message, capacity, "%s", e.what());
  } catch (const std::exception& e) {
    *kind = 2;
    std::snprintf(message, capacity, "%s", e.what());
  }
  return nullptr;
}
