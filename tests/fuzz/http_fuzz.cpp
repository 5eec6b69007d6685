// libFuzzer target: the server's HTTP request handling (Server::http_answer:
// Beast's parser with a connection's limits, then /, /metrics, /status,
// /healthz or 404). Whatever the bytes, an answer is empty or a whole
// HTTP/1.x response.
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string_view>

#include "wirefit/server/server.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::unique_ptr<wirefit::server::Server> server = [] {
    wirefit::server::ServerOptions o;
    o.listen = "127.0.0.1:0";
    o.http = "";
    o.insecure = true;
    o.think_threads = 1;
    return std::make_unique<wirefit::server::Server>(o);  // never started: nothing listens
  }();
  const std::string answer = server->http_answer({reinterpret_cast<const char*>(data), size});
  if (!answer.empty() && answer.rfind("HTTP/1.", 0) != 0) std::abort();
  return 0;
}
