#include "http.hpp"

#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <atomic>
#include <chrono>
#include <map>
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

// A request must arrive whole within a second of the connection; its answer within five.
constexpr auto kRequestDeadline = std::chrono::seconds(1);
constexpr auto kAnswerDeadline = std::chrono::seconds(5);

// Whether a request may see the server's peers: from loopback, or with the operator's token.
bool trusted(const http::request<http::string_body>& request, bool loopback, const std::optional<proto::Key>& token) {
  if (loopback) return true;
  if (!token) return false;
  const auto field = request[http::field::authorization];
  const std::string_view authorization(field.data(), field.size());
  constexpr std::string_view bearer = "Bearer ";
  if (authorization.substr(0, bearer.size()) != bearer) return false;
  const std::optional<proto::Key> given = proto::parse_key(authorization.substr(bearer.size()));
  return given && proto::keys_equal(*given, *token);
}

// The answer to one parsed request: GET goes to the handler, anything else is 405.
void fill_response(const http::request<http::string_body>& request, const HttpServer::Handler& handler,
                   bool is_trusted, http::response<http::string_body>& response) {
  response.version(request.version());
  response.keep_alive(false);
  std::string type, body;
  int status = 405;
  if (request.method() == http::verb::get) {
    status = handler(HttpRequest{std::string(request.target()), is_trusted}, type, body);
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

// Where a connection comes from, for the per-source cap: an IPv4 address, or an IPv6 address's /64
// (one host can hold a whole /64).
// An IPv4-mapped IPv6 address is its IPv4 address.
asio::ip::address unmapped(const asio::ip::address& a) {
  return a.is_v6() && a.to_v6().is_v4_mapped() ? asio::ip::address(a.to_v6().to_v4()) : a;
}

std::string source_of(const asio::ip::address& address) {
  const asio::ip::address a = unmapped(address);
  if (a.is_v4()) {
    const auto b = a.to_v4().to_bytes();
    return std::string(b.begin(), b.end());
  }
  const auto b = a.to_v6().to_bytes();
  return std::string(b.begin(), b.begin() + 8);
}

struct Live {
  int total = 0;
  std::map<std::string, int> by_source;  // at most kMaxConnections entries
};

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(tcp::socket socket, const HttpServer::Handler& handler, const std::optional<proto::Key>& token,
             Live& live, std::string source, bool loopback)
      : stream_(std::move(socket)), handler_(handler), token_(token), live_(live), source_(std::move(source)),
        loopback_(loopback) {
    ++live_.total;
    ++live_.by_source[source_];
  }
  ~Connection() {  // on the I/O thread, as the constructor
    --live_.total;
    if (--live_.by_source[source_] == 0) live_.by_source.erase(source_);
  }

  void run() {
    stream_.expires_after(kRequestDeadline);
    http::async_read(stream_, buffer_, request_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->respond(ec); });
  }

 private:
  void respond(beast::error_code ec) {
    if (ec) return;
    fill_response(request_, handler_, trusted(request_, loopback_, token_), response_);
    stream_.expires_after(kAnswerDeadline);
    http::async_write(stream_, response_, [self = shared_from_this()](beast::error_code, std::size_t) {
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    });
  }

  beast::tcp_stream stream_;
  const HttpServer::Handler& handler_;
  const std::optional<proto::Key>& token_;
  Live& live_;
  std::string source_;
  bool loopback_;
  beast::flat_buffer buffer_;
  http::request<http::string_body> request_;
  http::response<http::string_body> response_;
};

}  // namespace

class HttpServer::Impl {
 public:
  Impl(const std::string& host, std::uint16_t port, Handler handler, std::optional<proto::Key> token)
      : handler_(std::move(handler)), token_(token), acceptor_(io_), backoff_(io_) {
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
  std::uint64_t refused() const noexcept { return refused_.load(std::memory_order_relaxed); }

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
      beast::error_code peer_error;
      const tcp::endpoint peer = socket.remote_endpoint(peer_error);
      std::string source = peer_error ? std::string() : source_of(peer.address());
      const auto from_source = live_.by_source.find(source);
      if (peer_error || live_.total >= kMaxConnections ||
          (from_source != live_.by_source.end() && from_source->second >= kMaxPerSource)) {
        beast::error_code ignored;
        socket.close(ignored);  // at a cap: the client may retry
        refused_.fetch_add(1, std::memory_order_relaxed);
      } else {
        const bool loopback = unmapped(peer.address()).is_loopback();
        std::make_shared<Connection>(std::move(socket), handler_, token_, live_, std::move(source), loopback)->run();
      }
      accept();
    });
  }

  Handler handler_;
  std::optional<proto::Key> token_;
  asio::io_context io_;
  tcp::acceptor acceptor_;
  asio::steady_timer backoff_;
  Live live_;  // connections open (I/O thread)
  link::IoThread thread_{io_};
  std::uint16_t port_ = 0;
  std::atomic<std::uint64_t> refused_{0};  // connections closed at a cap
};

std::string answer_request(std::string_view bytes, const HttpServer::Handler& handler, bool loopback,
                           const std::optional<proto::Key>& token) {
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
  fill_response(parser.get(), handler, trusted(parser.get(), loopback, token), response);
  std::ostringstream out;
  out << response;
  return out.str();
}

HttpServer::HttpServer(const std::string& host, std::uint16_t port, Handler handler, std::optional<proto::Key> token)
    : impl_(std::make_unique<Impl>(host, port, std::move(handler), token)) {}
HttpServer::~HttpServer() { stop(); }
void HttpServer::start() { impl_->start(); }
void HttpServer::stop() { impl_->stop(); }
std::uint16_t HttpServer::port() const noexcept { return impl_->port(); }
std::uint64_t HttpServer::refused() const noexcept { return impl_->refused(); }

}  // namespace wirefit::server
