#include "http.hpp"

#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "wirefit/link/link.hpp"

namespace wirefit::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;

namespace {

constexpr auto kDeadline = std::chrono::seconds(5);

// The answer to one parsed request: GET goes to the handler, anything else is 405.
void fill_response(const http::request<http::string_body>& request, const HttpServer::Handler& handler,
                   http::response<http::string_body>& response) {
  response.version(request.version());
  response.keep_alive(false);
  std::string type, body;
  int status = 405;
  if (request.method() == http::verb::get) {
    status = handler(std::string(request.target()), type, body);
  } else {
    type = "text/plain";
    body = "only GET\n";
  }
  response.result(static_cast<http::status>(status));
  response.set(http::field::content_type, type);
  response.set(http::field::server, "wirefit-server");
  response.body() = std::move(body);
  response.prepare_payload();
}
/// Connections served at once; more are closed on arrival (each costs a descriptor).
constexpr int kMaxConnections = 64;

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(tcp::socket socket, const HttpServer::Handler& handler, int& live)
      : stream_(std::move(socket)), handler_(handler), live_(live) {
    ++live_;
  }
  ~Connection() { --live_; }  // on the I/O thread, as the constructor

  void run() {
    stream_.expires_after(kDeadline);
    http::async_read(stream_, buffer_, request_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->respond(ec); });
  }

 private:
  void respond(beast::error_code ec) {
    if (ec) return;
    fill_response(request_, handler_, response_);
    http::async_write(stream_, response_, [self = shared_from_this()](beast::error_code, std::size_t) {
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    });
  }

  beast::tcp_stream stream_;
  const HttpServer::Handler& handler_;
  int& live_;
  beast::flat_buffer buffer_;
  http::request<http::string_body> request_;
  http::response<http::string_body> response_;
};

}  // namespace

class HttpServer::Impl {
 public:
  Impl(const std::string& host, std::uint16_t port, Handler handler)
      : handler_(std::move(handler)), acceptor_(io_), backoff_(io_) {
    beast::error_code ec;
    const auto address = asio::ip::make_address(host, ec);
    if (ec) throw std::runtime_error("--http: '" + host + "' is not an IP address");
    const tcp::endpoint endpoint(address, port);
    acceptor_.open(endpoint.protocol());
    acceptor_.set_option(asio::socket_base::reuse_address(true));
    acceptor_.bind(endpoint, ec);
    if (ec) throw std::runtime_error("cannot bind http " + host + ":" + std::to_string(port) + ": " + ec.message());
    acceptor_.listen(asio::socket_base::max_listen_connections, ec);
    if (ec) throw std::runtime_error("cannot listen on http port: " + ec.message());
    port_ = acceptor_.local_endpoint().port();
  }

  void start() {
    accept();
    thread_.start();
  }

  void stop() {
    thread_.stop([this] {
      beast::error_code ignored;
      acceptor_.close(ignored);
      backoff_.cancel();
    });
  }

  std::uint16_t port() const noexcept { return port_; }

 private:
  void accept() {
    acceptor_.async_accept([this](beast::error_code ec, tcp::socket socket) {
      if (ec == asio::error::operation_aborted) return;
      if (ec) {
        // Out of descriptors (EMFILE, ENFILE) or another failure: wait before accepting again rather
        // than spin, and never end the process for it.
        backoff_.expires_after(std::chrono::milliseconds(100));
        backoff_.async_wait([this](beast::error_code e) {
          if (!e) accept();
        });
        return;
      }
      if (live_ >= kMaxConnections) {
        beast::error_code ignored;
        socket.close(ignored);  // at the cap: the client may retry
      } else {
        std::make_shared<Connection>(std::move(socket), handler_, live_)->run();
      }
      accept();
    });
  }

  Handler handler_;
  asio::io_context io_;
  tcp::acceptor acceptor_;
  asio::steady_timer backoff_;
  int live_ = 0;  // connections open (I/O thread)
  link::IoThread thread_{io_};
  std::uint16_t port_ = 0;
};

std::string answer_request(std::string_view bytes, const HttpServer::Handler& handler) {
  http::request_parser<http::string_body> parser;  // the limits http::async_read applies to a connection
  beast::error_code ec;
  std::size_t used = 0;
  while (used < bytes.size() && !parser.is_done()) {
    const std::size_t n = parser.put(asio::buffer(bytes.data() + used, bytes.size() - used), ec);
    if (ec == http::error::need_more) break;
    if (ec) return {};
    if (n == 0) break;
    used += n;
  }
  if (!parser.is_header_done()) return {};
  if (!parser.is_done()) {
    parser.put_eof(ec);
    if (ec || !parser.is_done()) return {};
  }
  http::response<http::string_body> response;
  fill_response(parser.get(), handler, response);
  std::ostringstream out;
  out << response;
  return out.str();
}

HttpServer::HttpServer(const std::string& host, std::uint16_t port, Handler handler)
    : impl_(std::make_unique<Impl>(host, port, std::move(handler))) {}
HttpServer::~HttpServer() { stop(); }
void HttpServer::start() { impl_->start(); }
void HttpServer::stop() { impl_->stop(); }
std::uint16_t HttpServer::port() const noexcept { return impl_->port(); }

}  // namespace wirefit::server
