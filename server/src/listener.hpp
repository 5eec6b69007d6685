#pragma once
// The server's transport (PROTOCOL.md): one I/O thread that owns the links
// (a UDP socket, a DDS partition, an in-process bus: wirefit/link/link.hpp),
// decodes and checks every datagram, keeps each session's clients (link,
// address, sequence, acknowledgements), feeds the core and delivers its
// snapshots and heartbeats. One thread for every link, so a session's
// experiences come from one thread whatever carries them.

#include <array>
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "core.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/server/server.hpp"

namespace wirefit::server {

class Listener final : public Delivery {
 public:
  /// Binds the socket and joins the DDS partition it is given. Throws
  /// std::runtime_error when it cannot.
  Listener(const ServerOptions& options, Core& core);
  ~Listener() override;

  void start();
  void stop();  // idempotent
  std::uint16_t port() const noexcept;  ///< the UDP port; 0 without UDP
  std::uint32_t sender_id() const noexcept;
  /// What it listens on: udp://HOST:PORT, dds://DOMAIN/PARTITION, mem://NAME.
  std::vector<std::string> links() const;
  /// Take nothing from this sender id from now on (this server's own clients: population-based
  /// training). Any thread.
  void ignore_sender(std::uint32_t sender);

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
