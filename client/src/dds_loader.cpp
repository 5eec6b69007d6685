// make_dds_link in the installed client library: Cyclone DDS is not linked
// in, so that a robot that learns in process or over UDP never loads it
// (nor OpenSSL and iceoryx, which it needs). The first dds:// address loads
// libwirefit-dds.so (dds_plugin.cpp) from this library's own directory;
// it stays loaded (DDS keeps threads of its own).
#include <dlfcn.h>

#include <array>
#include <mutex>
#include <stdexcept>
#include <string>

#include "wirefit/link/link.hpp"

namespace wirefit::link {
namespace {

using Open = Link* (*)(boost::asio::io_context*, const char*, int*, char*, std::size_t);

Open load_plugin() {
  static std::once_flag once;
  static Open open = nullptr;
  static std::string problem;
  std::call_once(once, [] {
    Dl_info self{};
    std::string path = WIREFIT_DDS_PLUGIN;
    if (dladdr(reinterpret_cast<void*>(&load_plugin), &self) != 0 && self.dli_fname != nullptr) {
      const std::string library = self.dli_fname;
      const auto slash = library.rfind('/');
      if (slash != std::string::npos) path = library.substr(0, slash + 1) + path;
    }
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      const char* why = dlerror();
      problem = "dds:// needs " + path + ", which did not load: " + (why != nullptr ? why : "unknown");
      return;
    }
    open = reinterpret_cast<Open>(dlsym(handle, "wirefit_dds_link_open"));
    if (open == nullptr) problem = path + " has no wirefit_dds_link_open";
  });
  if (open == nullptr) throw std::runtime_error(problem);
  return open;
}

}  // namespace

std::unique_ptr<Link> make_dds_link(boost::asio::io_context& io, const std::string& url) {
  const Open open = load_plugin();
  int kind = 0;
  std::array<char, 512> message{};
  Link* link = open(&io, url.c_str(), &kind, message.data(), message.size());
  if (link != nullptr) return std::unique_ptr<Link>(link);
  if (kind == 1) throw std::invalid_argument(message.data());
  throw std::runtime_error(message.data());
}

}  // namespace wirefit::link
