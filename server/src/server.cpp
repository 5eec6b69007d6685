#include "wirefit/server/server.hpp"

#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "core.hpp"
#include "dashboard.hpp"
#include "http.hpp"
#include "listener.hpp"
#include "population.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/proto/endpoint.hpp"

namespace wirefit::server {

using Clock = std::chrono::steady_clock;

std::string ServerOptions::validate() const {
  std::vector<link::Url> links;
  if (std::string p = listen_urls(*this, links); !p.empty()) return p;
  if (links.empty()) return "nothing to listen on: give --listen or --dds";
  if (!pbt_peers.empty()) {
    std::vector<link::Url> peers;
    if (std::string p = link::parse_url_list(pbt_peers, peers); !p.empty()) return "--pbt-peers: " + p;
    if (pbt_interval.count() < 100) return "--pbt-interval-ms must be at least 100";
  }
  proto::Endpoint e;
  if (!http.empty()) {
    if (std::string p = proto::parse_host_port(http, e); !p.empty()) return "--http: " + p;
  }
  if (think_threads < 0) return "think threads must be non-negative";
  if (think_cap < ThinkOptions::parameters_thinks) return "the think cap must be thinks (-2), none (-1) or at least 0";
  if (think_batch < 1) return "think batch must be positive";
  if (!(think_rate >= 0.0 && think_rate <= 1e9)) return "the think rate must be in [0, 1e9] replays per second";
  if (publish_interval.count() < 1 || heartbeat_interval.count() < 1 || persist_interval.count() < 1) {
    return "intervals must be at least 1 ms";
  }
  if (commit_interval.count() < 100 || commit_interval.count() > 1000000) {
    return "the commit interval must be in [0.1, 1000] ms";
  }
  if (max_sessions < 1 || max_clients_per_session < 1 || queue_capacity < 1 || max_replay_capacity < 1) {
    return "limits must be positive";
  }
  if (queue_bytes < (std::size_t{64} << 10) || session_memory < (std::size_t{1} << 20)) {
    return "the queue needs at least 64 KiB and a session at least 1 MiB";
  }
  constexpr std::size_t chunk_overhead = proto::kOverhead + proto::kTagSize + proto::kChunkHeaderSize;
  if (chunk_bytes < 64 || chunk_bytes + chunk_overhead > proto::kMaxDatagram) {
    return "chunk bytes must be in [64, " + std::to_string(proto::kMaxDatagram - chunk_overhead) + "]";
  }
  if (max_datagram < proto::kOverhead || max_datagram > proto::kMaxDatagram) {
    return "max datagram must be in [32, 65507]";
  }
  if (!(rate_limit >= 0)) return "the rate limit must be non-negative";
  if (snapshot_rate && !(*snapshot_rate >= 0 && std::isfinite(*snapshot_rate))) {
    return "the snapshot rate must be finite and non-negative";
  }
  if (!(max_magnitude >= 0 && std::isfinite(max_magnitude))) return "the largest magnitude must be finite and non-negative";
  if (insecure && (key || !session_keys.empty())) return "--insecure and keys exclude each other";
  if (shared_key && !key) return "a shared key needs the key";
  if (!insecure && !key && session_keys.empty()) {
    return "no key: give --key FILE (wirefit-keygen --deployment makes one), or --insecure on a trusted network";
  }
  return {};
}

/// The daemon's parts: the transport-independent core, the UDP transport
/// that feeds it, and the HTTP endpoints.
class Server::Impl {
 public:
  explicit Impl(const ServerOptions& o) : options_(validated(o)), core_(options_), listener_(options_, core_) {
    if (!options_.pbt_peers.empty()) {
      population_ = std::make_unique<Population>(options_, core_,
                                                 [this](std::uint32_t sender) { listener_.ignore_sender(sender); });
    }
    spdlog::default_logger_raw();  // create the logger registry before any of our threads logs
    if (!o.http.empty()) {
      proto::Endpoint h;
      proto::parse_host_port(o.http, h);
      http_ = std::make_unique<HttpServer>(
          h.host, h.port,
          [this](const HttpRequest& request, std::string& type, std::string& body) { return route(request, type, body); },
          options_.http_token);
    }
  }
  ~Impl() { stop(); }

  void start() {
    if (running_.exchange(true)) return;
    core_.start(listener_);
    listener_.start();
    if (population_) population_->start();
    if (http_) http_->start();
    std::string links;
    for (const std::string& name : listener_.links()) links += (links.empty() ? "" : ", ") + name;
    spdlog::info("wirefit-server {:08x} listening on {}{}, {} think thread(s) at {} priority{}",
                 listener_.sender_id(), links,
                 http_ ? ", http port " + std::to_string(http_->port()) : std::string(), core_.think_threads(),
                 think_priority_name(options_.think_priority), options_.budgeted ? ", budgeted thinking" : "");
  }

  void stop() {
    if (!running_.exchange(false)) return;
    if (http_) http_->stop();
    if (population_) population_->stop();
    listener_.stop();   // no more ingest
    core_.stop();  // stop thinking; flush every log and write every snapshot
    spdlog::info("wirefit-server stopped");
  }

  std::uint16_t udp_port() const { return listener_.port(); }
  void publish_now() { listener_.publish_all_soon(); }
  std::uint16_t http_port() const { return http_ ? http_->port() : 0; }
  const std::optional<proto::Key>& http_token() const { return options_.http_token; }

  std::string metrics() const {
    std::ostringstream m;
    listener_.write_metrics(m);
    core_.write_metrics(m);
    return m.str();
  }

  // `peers`: with the clients each session heard (their sender ids and addresses), which only a
  // trusted request sees (HttpRequest::trusted).
  std::string status(bool peers = true) const {
    nlohmann::json sessions = core_.status();
    listener_.decorate(sessions);
    if (!peers) {
      for (auto& session : sessions) session.erase("clients_heard");
    }
    std::uint64_t replays = 0;
    for (const auto& s : sessions) replays += s["replays"].get<std::uint64_t>();
    nlohmann::json j = listener_.status();
    j["uptime_seconds"] = std::chrono::duration<double>(Clock::now() - started_).count();
    j["think_threads"] = core_.think_threads();
    j["budgeted"] = options_.budgeted;
    j["think_rate"] = options_.think_rate;
    j["snapshot_rate_bytes"] = options_.snapshot_rate_in_use();  // per session a second (0: no cap)
    if (options_.think_cap == ThinkOptions::parameters_thinks) {
      j["think_cap"] = "thinks";
    } else if (options_.think_cap == ThinkOptions::unlimited) {
      j["think_cap"] = "none";
    } else {
      j["think_cap"] = options_.think_cap;
    }
    j["think_priority"] = think_priority_name(options_.think_priority);
    j["quality_figure"] = options_.quality == ServerOptions::Quality::fresh ? "fresh" : "replay";
    j["data_dir"] = options_.data_dir;
    std::string why;
    j["can_persist"] = core_.healthy(why);
    j["persist_problem"] = why;
    j["commit_interval_ms"] = std::chrono::duration<double, std::milli>(options_.commit_interval).count();
    j["replays"] = replays;
    j["memory_budget_bytes"] = core_.memory_budget();
    j["memory_reserved_bytes"] = core_.memory_reserved();
    j["sessions_refused_memory"] = core_.refused_for_memory();
    j["sessions_pending"] = core_.pending_sessions();
    j["http_connections_refused"] = http_ ? http_->refused() : 0;
    j["peer_detail"] = peers;
    j["sessions"] = sessions;
    j["pbt"] = population_ ? nlohmann::json{{"peers", options_.pbt_peers},
                                            {"interval_ms", options_.pbt_interval.count()},
                                            {"rounds", population_->rounds()}, {"adopted", population_->adopted()}}
                           : nlohmann::json(nullptr);
    return j.dump();
  }

  int route(const HttpRequest& request, std::string& type, std::string& body) {
    const std::string& target = request.target;
    if (target == "/" || target == "/index.html") {
      type = "text/html; charset=utf-8";
      body = dashboard_html();
      return 200;
    }
    if (target == "/metrics") {
      type = "text/plain; version=0.0.4";
      body = metrics();
      return 200;
    }
    if (target == "/status") {
      type = "application/json";
      body = status(request.trusted);
      return 200;
    }
    if (target == "/healthz") {
      // 200 while every session can persist (or there is no data directory); 503 and why otherwise.
      type = "text/plain";
      std::string why;
      if (core_.healthy(why)) {
        body = "ok\n";
        return 200;
      }
      body = "cannot persist: " + why + "\n";
      return 503;
    }
    type = "text/plain";
    body = "not found: try /, /metrics, /status or /healthz\n";
    return 404;
  }
 private:
  static const ServerOptions& validated(const ServerOptions& o) {
    if (const std::string problem = o.validate(); !problem.empty()) throw std::invalid_argument(problem);
    return o;
  }

  ServerOptions options_;
  Core core_;
  Listener listener_;
  std::unique_ptr<Population> population_;  // population-based training, when --pbt-peers
  std::unique_ptr<HttpServer> http_;
  std::atomic<bool> running_{false};
  const Clock::time_point started_ = Clock::now();
};

Server::Server(const ServerOptions& options) : impl_(std::make_unique<Impl>(options)) {}
Server::~Server() = default;
void Server::start() { impl_->start(); }
void Server::stop() { impl_->stop(); }
void Server::publish_now() { impl_->publish_now(); }
std::uint16_t Server::udp_port() const noexcept { return impl_->udp_port(); }
std::uint16_t Server::http_port() const noexcept { return impl_->http_port(); }
std::string Server::metrics() const { return impl_->metrics(); }
std::string Server::http_answer(std::string_view request, bool loopback) const {
  return answer_request(
      request,
      [this](const HttpRequest& r, std::string& type, std::string& body) { return impl_->route(r, type, body); },
      loopback, impl_->http_token());
}

std::string Server::status() const { return impl_->status(); }

}  // namespace wirefit::server
