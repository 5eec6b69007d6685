// The think scheduler and publishing: the think threads that give every
// session a round of its engine in turn, and each session's snapshots to the
// delivery paths with their quality figure (PROTOCOL.md §4).
#include "session.hpp"

namespace wirefit::server {

// ---- publishing -------------------------------------------------------------

void Core::publish(std::uint32_t id, Delivery& delivery) {
  Session* found = find(id);
  if (found == nullptr) return;
  Session& s = *found;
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
    s.replays_at_publish = c.replays;
    s.stored_at_publish = c.experiences_stored;
    s.resets_at_publish = c.divergence_resets;
    snap = s.engine.learner().snapshot();
    s.quality.store(s.engine.learner().recent_error(Session::kQualitySlice), std::memory_order_relaxed);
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
  delivery.deliver(s.id, snap.snapshot_id, encode_snapshot(snap), complete);
  s.published.fetch_add(1, std::memory_order_relaxed);
}

double Core::quality(std::uint32_t session) const {
  const Session* s = find(session);
  return s == nullptr ? std::numeric_limits<double>::quiet_NaN() : s->quality.load(std::memory_order_relaxed);
}

std::uint64_t Core::stored(std::uint32_t session) const {
  const Session* s = find(session);
  return s == nullptr ? 0 : s->engine.counters().stored;
}

bool Core::adopt(std::uint32_t session, const Snapshot& weights, double factor) {
  Session* s = find(session);
  if (s == nullptr) return false;
  const auto lock = lock_session(*s);
  Learner& learner = s->engine.learner();
  const double alpha = std::clamp(learner.parameters().alpha * factor, 1e-4, 1.0);
  if (learner.adopt(weights, alpha) != SnapshotError::ok) return false;
  s->adopted.fetch_add(1, std::memory_order_relaxed);
  s->alpha.store(alpha, std::memory_order_relaxed);
  return true;
}

void Core::publish_all(Delivery& delivery) {
  for (const std::uint32_t id : sessions()) publish(id, delivery);
}

// ---- thinking -----------------------------------------------------------------

void Core::think_loop(int thread) {
  std::size_t start = static_cast<std::size_t>(thread);
  while (running_.load(std::memory_order_acquire)) {
    bool worked = false;
    const std::size_t n = session_count_.load(std::memory_order_acquire);
    for (std::size_t k = 0; k < n; ++k) {
      Session& s = *slots_[(start + k) % n];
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
bool Core::think_once(Session& s) {
  const std::uint64_t resets = s.engine.counters().divergence_resets;
  const ThinkEngine::Round round = s.engine.step(s.rate, ReplayRate::Clock::now());
  const ThinkCounters after = s.engine.counters();
  if (after.divergence_resets != resets) {
    spdlog::warn("session {}: divergence detected; weights reset (experiences kept)", s.id);
  }
  if (!s.saturation_warned && rewards_mostly_saturated(after.rewards_saturated, after.stored)) {
    s.saturation_warned = true;  // once per session
    spdlog::warn("session {}: {} of {} rewards beyond +-{} saturate the reward transform (Eq 3.6): scale them "
                 "down (README, \"Rewards and units\")",
                 s.id, after.rewards_saturated, after.stored, reward_saturation_limit);
  }
  if (options_.budgeted && round.publish_due && s.engine.idle() && !s.publish_due.exchange(true)) {
    delivery_->publish_soon(s.id);  // the budget is met: publish now rather than at the next interval
  }
  return round.worked;
}

}  // namespace wirefit::server
