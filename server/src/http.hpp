#pragma once
// A small HTTP/1.1 server (Boost.Beast) for /metrics and /status: its own
// thread, loopback by default, one request per connection, a deadline on
// every connection so that a slow client cannot hold it.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

namespace wirefit::server {

class HttpServer {
 public:
  /// Returns the HTTP status and fills the content type and body for a target.
  using Handler = std::function<int(const std::string& target, std::string& type, std::string& body)>;
  /// Binds; throws std::runtime_error when it cannot.
  HttpServer(const std::string& host, std::uint16_t port, Handler handler);
  ~HttpServer();
  void start();
  void stop();
  std::uint16_t port() const noexcept;

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// One request's bytes answered as a connection answers them: parsed by
/// Beast with the same limits, GET routed to `handler`, the response
/// serialised. Empty when the bytes are not one whole valid request.
std::string answer_request(std::string_view request, const HttpServer::Handler& handler);

}  // namespace wirefit::server
