#pragma once
// The server's UDP transport (PROTOCOL.md): one I/O thread that owns the
// socket, decodes and checks every datagram, keeps each session's clients
// (address, sequence, acknowledgements), feeds the core and delivers its
// snapshots and heartbeats.

#include <array>
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <ostream>

#include "core.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/server/server.hpp"

namespace wirefit::server {

class UdpListener final : public Delivery {
 public:
  /// Binds the socket. Throws std::runtime_error when it cannot.
  UdpListener(const ServerOptions& options, Core& core);
  ~UdpListener() override;

  void start();
  void stop();  // idempotent
  std::uint16_t port() const noexcept;
  std::uint32_t sender_id() const noexcept;

  void deliver(std::uint32_t session, std::uint64_t snapshot_id, std::span<const std::uint8_t> snapshot,
               bool complete) override;
  void publish_soon(std::uint32_t session) override;
  void durable_soon(std::uint32_t session) override;
  void session_opened(std::uint32_t session, bool created) override;

  void write_metrics(std::ostream& out) const;
  /// Transport-wide fields of /status.
  nlohmann::json status() const;
  /// Add this transport's per-session fields (clients, datagrams, losses) to the core's session objects.
  void decorate(nlohmann::json& sessions) const;

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace wirefit::server
