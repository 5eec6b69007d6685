#pragma once
// A small HTTP/1.1 server (Boost.Beast) for /metrics and /status: its own
// thread, loopback by default, one request per connection, a second to send
// the request and at most 8 connections from one address (of 64), so that
// slow clients cannot hold it for others.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "wirefit/proto/auth.hpp"

namespace wirefit::server {

/// What a handler is told of a request: its target, and whether it may see detail about the
/// server's peers (it came from loopback, or carried `Authorization: Bearer <the operator token>`).
struct HttpRequest {
  std::string target;
  bool trusted = false;
};

class HttpServer {
 public:
  /// Returns the HTTP status and fills the content type and body for a request.
  using Handler = std::function<int(const HttpRequest& request, std::string& type, std::string& body)>;
  /// Connections served at once, and from one address (an IPv4 address, an IPv6 /64).
  static constexpr int kMaxConnections = 64, kMaxPerSource = 8;
  /// Binds; throws std::runtime_error when it cannot. `token`: the operator's bearer token.
  HttpServer(const std::string& host, std::uint16_t port, Handler handler, std::optional<proto::Key> token = {});
  ~HttpServer();
  void start();
  void stop();
  std::uint16_t port() const noexcept;
  /// Connections closed on arrival at a cap.
  std::uint64_t refused() const noexcept;

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// One request's bytes answered as a connection from loopback (`loopback`) or elsewhere answers
/// them: parsed by Beast with the same limits, GET routed to `handler`, the response serialised.
/// Empty when the bytes are not one whole valid request.
std::string answer_request(std::string_view request, const HttpServer::Handler& handler, bool loopback = true,
                           const std::optional<proto::Key>& token = std::nullopt);

}  // namespace wirefit::server
