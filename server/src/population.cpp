#include "population.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <sstream>

namespace wirefit::server {

Population::Population(const ServerOptions& options, Core& core, std::function<void(std::uint32_t)> ignore)
    : options_(options), core_(core), ignore_(std::move(ignore)) {}

Population::~Population() { stop(); }

void Population::start() {
  workers_.start(1, [this](int) { loop(); });
}

void Population::stop() {
  if (!workers_.stop([this] {
        std::lock_guard lock(mutex_);
        wake_.notify_all();
      })) {
    return;
  }
  peers_.clear();
}

void Population::loop() {
  std::unique_lock lock(mutex_);
  while (workers_.running()) {
    wake_.wait_for(lock, options_.pbt_interval);
    if (!workers_.running()) break;
    lock.unlock();
    round();
    lock.lock();
  }
}

void Population::round() {
  rounds_.fetch_add(1, std::memory_order_relaxed);
  for (const std::uint32_t session : core_.sessions()) {
    // A session that stored nothing new for three rounds is idle: its client of the other servers
    // (a thread and, over DDS, a participant) goes until the session is fed again.
    const std::uint64_t stored = core_.stored(session);
    Idle& idle = idle_[session];
    idle.rounds = stored == idle.stored ? idle.rounds + 1 : 0;
    idle.stored = stored;
    auto it = peers_.find(session);
    if (idle.rounds >= 3) {
      if (it != peers_.end()) peers_.erase(it);
      continue;
    }
    if (it == peers_.end()) {
      // A client of the session towards the other servers, following the best of them; it acts
      // and learns nothing. Its first round only finds them.
      proto::Hello hello;
      if (!core_.answer(session, hello)) continue;
      ClientOptions o;
      o.state_size = static_cast<int>(hello.state_size);
      o.action_size = static_cast<int>(hello.action_size);
      o.parameters = hello.parameters;
      std::stringstream list(options_.pbt_peers);
      for (std::string url; std::getline(list, url, ',');) o.servers.push_back(url);
      o.session = session;
      if (const std::optional<proto::Key> key = options_.key_for(session)) {
        o.key = *key;
        // The weights it takes go into this server's session: with a signing key, only those the
        // population's servers signed (they share the key, PROTOCOL.md §8); without, from any
        // holder of the session key, which the server warned about at start.
        if (options_.signing_seed) {
          o.server_public_key = proto::signing_key_from_seed(*options_.signing_seed).public_key;
        } else {
          o.unpinned = true;
        }
      } else {
        o.insecure = true;
      }
      o.follow_best = true;
      o.queue_capacity = 1;
      o.resend_capacity = 1;
      o.flush_interval = std::chrono::milliseconds(50);  // it sends no experiences: no need to wake each ms
      while (o.client_id == 0) o.client_id = static_cast<std::uint32_t>(rng_());
      ignore_(o.client_id);  // its HELLOs reach this server too on a bus
      try {
        peers_.emplace(session, std::make_unique<Client>(o));
      } catch (const std::exception& e) {
        spdlog::warn("session {}: population-based training cannot reach {}: {}", session, options_.pbt_peers,
                     e.what());
      }
      continue;
    }
    const ClientStats peer = it->second->stats();
    const double own = core_.quality(session), best = peer.followed_quality;
    if (!std::isfinite(own) || !std::isfinite(best) || !peer.server_alive || peer.snapshots_applied == 0) continue;
    if (own <= kLag * best) continue;
    const double factor = std::uniform_int_distribution<int>(0, 1)(rng_) == 0 ? 0.8 : 1.25;
    if (core_.adopt(session, it->second->snapshot(), factor)) {
      adopted_.fetch_add(1, std::memory_order_relaxed);
      spdlog::info("session {}: quality {:.4g} lags server {:08x}'s {:.4g}: took its weights, learning rate x{}",
                   session, own, peer.followed_server_id, best, factor);
    }
  }
}

}  // namespace wirefit::server
