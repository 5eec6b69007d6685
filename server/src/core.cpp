// The think server's core: its four parts made and wired together, and what
// the transports call, routed to them. Feeding a session its experiences,
// and the marks of what each client sent by its own numbering (PROTOCOL.md
// §6), are the core's own.
#include "core.hpp"

#include <algorithm>
#include <cmath>

#include "session.hpp"

namespace wirefit::server {

Core::Core(const ServerOptions& o)
    : options_(o), store_(options_), registry_(options_, store_), scheduler_(options_, registry_), metrics_(registry_) {
  store_.restore_all(registry_);
}

Core::~Core() {
  stop();
  // Then the sessions go, and their logs flush in their destructors.
}

// Each part starts and stops once however often it is asked.
void Core::start(Delivery& delivery) {
  scheduler_.start(delivery);
  store_.start(registry_, delivery);
  registry_.start(delivery);
}

void Core::stop() {
  registry_.stop();   // nothing new is made
  scheduler_.stop();  // nothing thinks
  store_.stop();      // every log committed and every snapshot written
}

Core::Open Core::open(std::uint32_t id, const proto::Hello& hello) { return registry_.open(id, hello); }

bool Core::answer(std::uint32_t id, proto::Hello& out) const {
  const Session* s = registry_.find(id);
  if (s == nullptr) return false;
  out = s->hello;
  return true;
}

std::vector<std::uint32_t> Core::sessions() const { return registry_.ids(); }

bool Core::healthy(std::string& why) const { return store_.healthy(registry_, why); }

void Core::publish(std::uint32_t id, Delivery& delivery) {
  if (Session* s = registry_.find(id)) ThinkScheduler::publish(*s, delivery);
}

void Core::publish_all(Delivery& delivery) {
  for (const std::uint32_t id : sessions()) publish(id, delivery);
}

double Core::quality(std::uint32_t id) const {
  const Session* s = registry_.find(id);
  return s == nullptr ? std::numeric_limits<double>::quiet_NaN() : s->quality.load(std::memory_order_relaxed);
}

std::uint64_t Core::stored(std::uint32_t id) const {
  const Session* s = registry_.find(id);
  return s == nullptr ? 0 : s->engine.counters().stored;
}

bool Core::adopt(std::uint32_t id, const Snapshot& weights, double factor) {
  Session* s = registry_.find(id);
  return s != nullptr && ThinkScheduler::adopt(*s, weights, factor);
}

namespace {

// ServerOptions::max_magnitude: every state, next-state and reward component within ±bound (0: any).
bool within_magnitude(const ExperienceView& e, double bound) noexcept {
  if (bound <= 0.0) return true;
  const auto small = [bound](double v) { return std::abs(v) <= bound; };
  return small(e.reward) && std::all_of(e.state.begin(), e.state.end(), small) &&
         std::all_of(e.next_state.begin(), e.next_state.end(), small);
}

}  // namespace

proto::DecodeError Core::ingest(std::uint32_t id, std::uint32_t client, const proto::ExperienceBatchView& batch,
                                std::uint64_t& accepted) {
  accepted = 0;
  Session* found = registry_.find(id);
  if (found == nullptr) return proto::DecodeError::unknown_session;
  Session& s = *found;
  if (batch.state_size() != s.state_size || batch.action_size() != s.action_size) {
    return proto::DecodeError::wrong_shape;
  }
  std::uint64_t next = 0;
  {
    std::lock_guard lock(s.io_mutex);
    if (s.clients.size() >= Session::kMaxClients && s.clients.find(client) == s.clients.end()) {
      s.clients.erase(s.clients.begin());  // bounded: a client unheard of for long loses its dedup mark
    }
    Session::ClientMark& mark = s.clients[client];
    std::size_t chunk = 0;
    for (std::size_t i = 0; i < batch.count(); ++i) {
      const std::uint64_t number = batch.first() + i;
      if (mark.has(number)) {
        s.duplicates.fetch_add(1, std::memory_order_relaxed);  // resent: kept already
        continue;
      }
      if (const std::uint64_t n = mark.add(number)) s.forgotten.fetch_add(n, std::memory_order_relaxed);
      ExperienceRecord& r = s.incoming[chunk];
      batch.read(i, r);
      const ExperienceView e = r.view();
      // Checked again here (sizes, finiteness; §6.7.1): nothing bad reaches a learner or a log.
      Status st = check_experience(e, s.state_size, s.action_size, SanityLimits{});
      if (st == Status::ok && !within_magnitude(e, options_.max_magnitude)) st = Status::out_of_limits;
      if (st != Status::ok) {
        s.rejected[static_cast<std::size_t>(st)].fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      if (s.log && !s.log->append_record(s.next_index, client, number, batch.record(i))) {
        mark.held = std::min(mark.held, number);
      }
      ++s.next_index;
      const double average = s.reward_seen ? s.recent_reward.load(std::memory_order_relaxed) : e.reward;
      s.recent_reward.store(average + 0.001 * (e.reward - average), std::memory_order_relaxed);
      s.reward_seen = true;
      s.incoming_views[chunk++] = e;
      ++accepted;
      if (chunk == Session::kIngestChunk) {
        s.engine.submit_all(std::span<const ExperienceView>(s.incoming_views.data(), chunk));
        chunk = 0;
      }
    }
    if (chunk > 0) s.engine.submit_all(std::span<const ExperienceView>(s.incoming_views.data(), chunk));
    next = mark.next;
  }
  if (!s.log) {
    std::lock_guard lock(s.durable_mutex);  // without a data directory, received is all there is
    s.durable[client] = next;
  }
  s.accepted.fetch_add(accepted, std::memory_order_relaxed);
  scheduler_.wake();
  return proto::DecodeError::ok;
}

void Core::forget_below(std::uint32_t id, std::uint32_t client, std::uint64_t lowest) {
  Session* s = registry_.find(id);
  if (s == nullptr) return;
  std::uint64_t next = 0;
  {
    std::lock_guard lock(s->io_mutex);
    const auto it = s->clients.find(client);
    if (it == s->clients.end()) return;
    if (const std::uint64_t gaps = it->second.forget_below(lowest)) s->missing.fetch_add(gaps, std::memory_order_relaxed);
    next = it->second.next;
  }
  if (!s->log) {
    std::lock_guard lock(s->durable_mutex);
    s->durable[client] = next;
  }
}

std::uint64_t Core::durable(std::uint32_t id, std::uint32_t client) const {
  const Session* s = registry_.find(id);
  if (s == nullptr) return 0;
  std::lock_guard lock(s->durable_mutex);
  const auto it = s->durable.find(client);
  return it == s->durable.end() ? 0 : it->second;
}

}  // namespace wirefit::server
