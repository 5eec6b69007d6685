#pragma once
/// @file
/// What carries the protocol's datagrams (PROTOCOL.md §2) between a client
/// and its servers: a UDP socket, a Cyclone DDS topic (§9), or an in-process
/// bus for tests. The client's and the server's transports are written once
/// over this interface, so every check, key, cookie and acknowledgement is
/// the same whatever carries the bytes. Not installed.

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>

namespace wirefit::link {

/// Where a datagram came from or goes on one link: an IP address (16 bytes,
/// IPv4 in the first 4) and port (little-endian) over UDP; a peer's id (the
/// first 4 bytes) on a bus. All zeros on a bus: every peer (`broadcast`).
struct Address {
  std::uint8_t link = 0;  ///< which of its owner's links (a server may have several)
  std::array<std::uint8_t, 18> bytes{};
  bool operator==(const Address&) const = default;
};

class Link {
 public:
  /// A datagram received (`bytes` empty and `oversize` true: one too large
  /// for a datagram, dropped by the link). Called on the io_context's thread.
  using Receive = std::function<void(std::span<const std::uint8_t> bytes, const Address& from, bool oversize)>;
  /// A peer can now hear this link's broadcasts, or answer them (DDS: a
  /// reader matched this link's writer, or a writer its reader). Called on
  /// the io_context's thread.
  using Joined = std::function<void()>;

  virtual ~Link() = default;
  /// Start receiving on the link's io_context; `index` is stamped into
  /// every address this link gives.
  virtual void start(std::uint8_t index, Receive receive, Joined joined) = 0;
  /// Stop receiving. Call it after the io_context's thread has stopped and
  /// before the io_context goes; idempotent.
  virtual void stop() = 0;
  /// Send one datagram now, without blocking; false when it was refused.
  /// Called on the io_context's thread.
  virtual bool send(std::span<const std::uint8_t> bytes, const Address& to) = 0;
  /// Whether peers are found by broadcasting to `broadcast()` (DDS, bus);
  /// over UDP the client names its servers.
  virtual bool discovers() const noexcept = 0;
  Address broadcast() const noexcept { return {}; }
  /// "udp 127.0.0.1:7700", "dds 1a2b3c4d": a peer, for logs and /status.
  virtual std::string describe(const Address& peer) const = 0;
  /// "udp://127.0.0.1:7700", "dds://0/lab", "mem://bus": this link.
  virtual std::string name() const = 0;
  /// The UDP port bound; 0 on a bus.
  virtual std::uint16_t port() const noexcept { return 0; }
  /// Datagrams dropped before they were handed on (a receiving queue full).
  virtual std::uint64_t dropped() const noexcept { return 0; }
};

/// Every link works on the io_context it is made with: it hands what it
/// receives to its owner on that context's thread.
///
/// A UDP socket bound to HOST:PORT (numeric; port 0 picks one) with a
/// receive buffer of `receive_buffer` bytes. Throws std::runtime_error when
/// it cannot be bound.
std::unique_ptr<Link> make_udp_link(boost::asio::io_context& io, const std::string& host, std::uint16_t port,
                                    int receive_buffer);
/// The address of HOST:PORT over UDP (a name is resolved, IPv4; the text is
/// link::parse_url's); empty when it is one, otherwise why not.
std::string udp_address(const std::string& host, std::uint16_t port, Address& out);

/// An in-process bus named `bus`: every link of that name in this process
/// hears the others (tests, without sockets).
std::unique_ptr<Link> make_memory_link(boost::asio::io_context& io, const std::string& bus);

/// Cyclone DDS, `dds://DOMAIN/PARTITION` (PROTOCOL.md §9); the participant
/// takes its configuration from CYCLONEDDS_URI as usual. Throws
/// std::invalid_argument for a bad address, std::runtime_error when DDS
/// refuses (or, in the installed client library, when libwirefit-dds.so
/// cannot be loaded).
std::unique_ptr<Link> make_dds_link(boost::asio::io_context& io, const std::string& url);
/// The DDS link itself (src/dds_link.cpp). make_dds_link calls it where
/// Cyclone DDS is linked in (src/dds_direct.cpp: this tree's programs) and
/// loads it where it is not (the installed client library,
/// client/src/dds_loader.cpp).
std::unique_ptr<Link> open_dds_link(boost::asio::io_context& io, const std::string& url);

/// The thread an io_context runs on (a transport's I/O thread). `start` runs the context on it;
/// `stop` runs `last` there, stops the context and joins (idempotent; the destructor stops too).
class IoThread {
 public:
  explicit IoThread(boost::asio::io_context& io) : io_(io) {}
  ~IoThread() { stop(); }
  IoThread(const IoThread&) = delete;
  IoThread& operator=(const IoThread&) = delete;

  void start() { thread_ = std::thread([this] { io_.run(); }); }
  void stop(std::function<void()> last = {}) {
    if (!thread_.joinable()) return;
    boost::asio::post(io_, [this, last = std::move(last)] {
      if (last) last();
      io_.stop();
    });
    thread_.join();
  }

 private:
  boost::asio::io_context& io_;
  std::thread thread_;
};

/// A random non-zero 32-bit id (a bus peer's).
std::uint32_t random_peer_id();

/// The peer id an address on a bus carries.
inline std::uint32_t peer_id(const Address& a) noexcept {
  return static_cast<std::uint32_t>(a.bytes[0]) | static_cast<std::uint32_t>(a.bytes[1]) << 8 |
         static_cast<std::uint32_t>(a.bytes[2]) << 16 | static_cast<std::uint32_t>(a.bytes[3]) << 24;
}
inline Address peer_address(std::uint32_t id, std::uint8_t link) noexcept {
  Address a;
  a.link = link;
  for (int i = 0; i < 4; ++i) a.bytes[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(id >> (8 * i));
  return a;
}

}  // namespace wirefit::link
