#pragma once
/// @file
/// The think server (act-learn-think-C/S, §5.3, Fig 5.6): receives
/// experiences from act clients, keeps a learner and replay buffer per
/// session, thinks on every core it is given and pushes weight snapshots
/// back. Many sessions at once; many clients (a fleet) per session.
///
/// Threads: one I/O thread owns the UDP socket, the sessions' client lists
/// and the experience logs; think threads share the sessions
/// fairly, one batch of replays per session per pass; an HTTP thread serves
/// /metrics and /status. Its options are wirefit/server/options.hpp.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "wirefit/server/options.hpp"

namespace wirefit::server {

class Server {
 public:
  /// Binds the sockets and restores the sessions in `data_dir`. Throws
  /// std::invalid_argument for bad options, std::runtime_error when a
  /// socket cannot be bound or the data directory cannot be used.
  explicit Server(const ServerOptions& options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  void start();
  /// Graceful stop: stop thinking, flush every log, write every snapshot. Idempotent.
  void stop();
  /// Publish every session whose weights changed since its last publish, now, as the publish
  /// interval does (wirefit-server: SIGUSR1). Any thread; returns at once.
  void publish_now();

  std::uint16_t udp_port() const noexcept;
  std::uint16_t http_port() const noexcept;  ///< 0 without HTTP
  /// Prometheus text exposition (the /metrics body).
  std::string metrics() const;
  /// The /status body: a JSON object.
  std::string status() const;
  /// The bytes of an HTTP request answered as the HTTP endpoint answers them, for a connection
  /// from loopback or (`loopback` false) from elsewhere (empty when they are not one whole valid
  /// request); works without --http.
  std::string http_answer(std::string_view request, bool loopback = true) const;

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace wirefit::server
