// The UDP link: one socket, received into one buffer on the io_context's thread.
#include <algorithm>
#include <array>
#include <optional>
#include <stdexcept>
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it
#include <boost/asio.hpp>

#include "wirefit/link/link.hpp"

namespace wirefit::link {
namespace {

namespace asio = boost::asio;
using asio::ip::udp;

Address to_address(const udp::endpoint& e, std::uint8_t link) {
  Address out;
  out.link = link;
  if (e.address().is_v4()) {
    const auto b = e.address().to_v4().to_bytes();
    std::copy(b.begin(), b.end(), out.bytes.begin());
  } else {
    const auto b = e.address().to_v6().to_bytes();
    std::copy(b.begin(), b.end(), out.bytes.begin());
  }
  out.bytes[16] = static_cast<std::uint8_t>(e.port());
  out.bytes[17] = static_cast<std::uint8_t>(e.port() >> 8);
  return out;
}

bool is_v4(const Address& a) {
  return std::all_of(a.bytes.begin() + 4, a.bytes.begin() + 16, [](std::uint8_t b) { return b == 0; });
}

udp::endpoint to_endpoint(const Address& a) {
  const auto port = static_cast<std::uint16_t>(a.bytes[16] | a.bytes[17] << 8);
  if (is_v4(a)) {
    asio::ip::address_v4::bytes_type b{};
    std::copy(a.bytes.begin(), a.bytes.begin() + 4, b.begin());
    return {asio::ip::address_v4(b), port};
  }
  asio::ip::address_v6::bytes_type b{};
  std::copy(a.bytes.begin(), a.bytes.begin() + 16, b.begin());
  return {asio::ip::address_v6(b), port};
}

class UdpLink final : public Link {
 public:
  UdpLink(asio::io_context& io, const std::string& host, std::uint16_t port, int receive_buffer) {
    boost::system::error_code ec;
    address_ = asio::ip::make_address(host, ec);
    if (ec) throw std::runtime_error("'" + host + "' is not an IP address");
    socket_.emplace(io);
    socket_->open(address_.is_v6() ? udp::v6() : udp::v4());
    socket_->set_option(asio::socket_base::receive_buffer_size(receive_buffer));
    socket_->bind(udp::endpoint(address_, port), ec);
    if (ec) {
      throw std::runtime_error("cannot bind udp://" + address_.to_string() + ":" + std::to_string(port) + ": " +
                               ec.message());
    }
    socket_->non_blocking(true);
    port_ = socket_->local_endpoint().port();
  }

  void start(std::uint8_t index, Receive receive, Joined) override {
    index_ = index;
    receive_ = std::move(receive);
    receive_next();
  }

  void stop() override {
    if (!socket_) return;
    boost::system::error_code ec;
    socket_->close(ec);
    socket_.reset();
  }

  bool send(std::span<const std::uint8_t> bytes, const Address& to) override {
    boost::system::error_code ec;
    socket_->send_to(asio::buffer(bytes.data(), bytes.size()), to_endpoint(to), 0, ec);
    return !ec;
  }

  bool discovers() const noexcept override { return false; }
  std::string describe(const Address& peer) const override {
    const udp::endpoint e = to_endpoint(peer);
    return "udp " + e.address().to_string() + ":" + std::to_string(e.port());
  }
  std::string name() const override { return "udp://" + address_.to_string() + ":" + std::to_string(port_); }
  std::uint16_t port() const noexcept override { return port_; }

 private:
  void receive_next() {
    socket_->async_receive_from(asio::buffer(buffer_), from_, [this](const boost::system::error_code& ec,
                                                                     std::size_t n) {
      if (ec == asio::error::operation_aborted || !socket_) return;
      if (!ec) {
        receive_(std::span<const std::uint8_t>(buffer_.data(), n), to_address(from_, index_), false);
      } else if (ec == asio::error::message_size) {
        receive_({}, to_address(from_, index_), true);
      }
      receive_next();
    });
  }

  asio::ip::address address_;
  std::uint16_t port_ = 0;
  std::uint8_t index_ = 0;
  Receive receive_;
  std::optional<udp::socket> socket_;
  std::array<std::uint8_t, 65536> buffer_{};
  udp::endpoint from_;
};

}  // namespace

std::unique_ptr<Link> make_udp_link(asio::io_context& io, const std::string& host, std::uint16_t port,
                                    int receive_buffer) {
  return std::make_unique<UdpLink>(io, host, port, receive_buffer);
}

std::string udp_address(const std::string& host, std::uint16_t port, Address& out) {
  asio::io_context io;
  udp::resolver resolver(io);
  boost::system::error_code ec;
  const auto results = resolver.resolve(udp::v4(), host, std::to_string(port), ec);
  if (ec || results.empty()) return "cannot resolve '" + host + ":" + std::to_string(port) + "': " + ec.message();
  out = to_address(results.begin()->endpoint(), 0);
  return {};
}

}  // namespace wirefit::link
