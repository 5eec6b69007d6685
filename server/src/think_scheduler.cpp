// The think scheduler and publishing: the think threads that give every
// session a round of its engine in turn, and each session's snapshots to the
// delivery paths with their quality figure (PROTOCOL.md §4).
#include "think_scheduler.hpp"

#include "session.hpp"
#include "session_registry.hpp"

namespace wirefit::server {

ThinkScheduler::ThinkScheduler(const ServerOptions& o, const SessionRegistry& registry)
    : options_(o), registry_(registry), threads_(o.think_threads) {
  if (threads_ == 0) threads_ = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) - 1);
}

ThinkScheduler::~ThinkScheduler() { stop(); }

void ThinkScheduler::start(Delivery& delivery) {
  if (workers_.running()) return;
  delivery_ = &delivery;
  // §5.2: idle priority keeps thinking below ingest and everything else on
  // the machine; normal (the default) suits a dedicated think server.
  workers_.start(threads_, [this](int t) { loop(t); }, options_.think_priority);
}

void ThinkScheduler::stop() {
  workers_.stop([this] {
    std::lock_guard lock(wake_mutex_);
    wake_.notify_all();
  });
}

// ---- publishing -------------------------------------------------------------

void ThinkScheduler::publish(Session& s, Delivery& delivery) {
  s.publish_due.store(false, std::memory_order_relaxed);
  Snapshot snap;
  bool complete = false;
  {
    const auto lock = lock_session(s);
    const LearnerCounters& c = s.engine.learner().counters();
    if (c.replays == s.replays_at_publish && c.divergence_resets == s.resets_at_publish &&
        (s.engine.learner().scaling_fixed() || c.experiences_stored == s.stored_at_publish)) {
      return;
    }
    // ServerOptions::snapshot_rate: in debt, this publish waits for an interval to come (the state
    // above is not marked published, so the next one sends these weights or newer).
    if (s.snapshot_bytes.allowance(ReplayRate::Clock::now()) == 0) {
      s.snapshots_deferred.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    s.replays_at_publish = c.replays;
    s.stored_at_publish = c.experiences_stored;
    s.resets_at_publish = c.divergence_resets;
    snap = s.engine.learner().snapshot();
    s.quality.store(s.engine.options().score_fresh ? s.engine.fresh_error()
                                                   : s.engine.learner().recent_error(Session::kQualitySlice),
                    std::memory_order_relaxed);
    s.engine.published();
    // Everything ingested so far is stored (and, budgeted, thought about):
    // this snapshot can acknowledge every client's experiences.
    complete = s.engine.idle();
  }
  std::lock_guard lock(s.io_mutex);
  // PROTOCOL.md §6: ids increase for as long as the data directory lives.
  s.last_snapshot_id = std::max(s.last_snapshot_id + 1, snap.replays);
  snap.snapshot_id = s.last_snapshot_id;
  s.snapshot_id.store(snap.snapshot_id, std::memory_order_relaxed);
  // A robot acts on the first network only: the twin (Algorithm::modern) stays
  // on the server, in its own snapshot files (SNAPSHOT.md, "The twin").
  snap.twin_weights.clear();
  const std::vector<std::uint8_t> bytes = encode_snapshot(snap);
  s.snapshot_bytes.spent(bytes.size());
  delivery.deliver(s.id, snap.snapshot_id, bytes, complete, [&s](std::uint32_t client) {
    const auto it = s.clients.find(client);  // io_mutex held
    return it == s.clients.end() ? std::uint64_t{0} : it->second.next;
  });
  s.published.fetch_add(1, std::memory_order_relaxed);
}

bool ThinkScheduler::adopt(Session& s, const Snapshot& weights, double factor) {
  const auto lock = lock_session(s);
  const double alpha = std::clamp(s.engine.learner().parameters().alpha * factor, 1e-4, 1.0);
  if (s.engine.adopt(weights, alpha) != SnapshotError::ok) return false;
  s.adopted.fetch_add(1, std::memory_order_relaxed);
  s.alpha.store(alpha, std::memory_order_relaxed);
  return true;
}

// ---- thinking -----------------------------------------------------------------

void ThinkScheduler::loop(int thread) {
  std::size_t start = static_cast<std::size_t>(thread);
  while (workers_.running()) {
    bool worked = false;
    const std::size_t n = registry_.count();
    for (std::size_t k = 0; k < n; ++k) {
      Session& s = registry_.at((start + k) % n);
      if (s.waiting.load(std::memory_order_relaxed) > 0) continue;  // someone waits for it: let them have it
      std::unique_lock lock(s.mutex, std::try_to_lock);
      if (lock.owns_lock()) worked = think_once(s) || worked;
    }
    ++start;
    if (!worked) {
      std::unique_lock lock(wake_mutex_);
      wake_.wait_for(lock, std::chrono::microseconds(500));
    }
  }
}

// One fair share of a session: one round of its engine.
bool ThinkScheduler::think_once(Session& s) {
  const std::uint64_t resets = s.engine.counters().divergence_resets;
  const ThinkEngine::Round round = s.engine.step(s.rate, ReplayRate::Clock::now());
  const ThinkCounters after = s.engine.counters();
  if (after.divergence_resets != resets) {
    spdlog::warn("session {}: divergence detected; weights reset (experiences kept)", s.id);
  }
  if (!s.saturation_warned && rewards_mostly_saturated(after.rewards_saturated, after.stored)) {
    s.saturation_warned = true;  // once per session
    spdlog::warn("session {}: {} of {} rewards beyond +-{} saturate the reward transform (Eq 3.6): scale them "
                 "down (docs/EMBEDDING.md, \"Rewards and units\")",
                 s.id, after.rewards_saturated, after.stored, reward_saturation_limit);
  }
  if (options_.budgeted && round.publish_due && s.engine.idle() && !s.publish_due.exchange(true)) {
    delivery_->publish_soon(s.id);  // the budget is met: publish now rather than at the next interval
  }
  return round.worked;
}

}  // namespace wirefit::server
