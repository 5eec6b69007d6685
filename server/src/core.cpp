// The session registry of the think server: making sessions (from a HELLO, or
// restored), finding them, feeding them experiences, and the marks of what
// each client sent (Core; the other parts are store.cpp, think_scheduler.cpp
// and core_report.cpp).
#include "session.hpp"

namespace wirefit::server {

Core::Core(const ServerOptions& o) : options_(o), memory_budget_(o.memory > 0 ? o.memory : half_the_memory()) {
  slots_.resize(o.max_sessions);
  think_threads_ = o.think_threads;
  if (think_threads_ == 0) {
    think_threads_ = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) - 1);
  }
  if (!o.data_dir.empty()) restore_all();
}


Core::~Core() {
  stop();
  // Before the sessions go: their logs flush in their destructors.
}

void Core::start(Delivery& delivery) {
  if (running_.exchange(true)) return;
  delivery_ = &delivery;
  for (int t = 0; t < think_threads_; ++t) {
    thinkers_.emplace_back([this, t] { think_loop(t); });
    // §5.2: idle priority keeps thinking below ingest and everything else on
    // the machine; normal (the default) suits a dedicated think server.
    if (options_.think_priority != ThinkPriority::normal) set_think_priority(thinkers_.back(), options_.think_priority);
  }
  committer_ = std::thread([this] { commit_loop(); });
  creator_ = std::thread([this] { creation_loop(); });
  if (!options_.data_dir.empty()) {
    persister_ = std::thread([this] {
      std::unique_lock lock(persist_mutex_);
      while (running_.load()) {
        persist_wake_.wait_for(lock, options_.persist_interval);
        if (!running_.load()) break;
        for (std::size_t i = 0; i < session_count_.load(std::memory_order_acquire); ++i) persist(*slots_[i]);
      }
    });
  }
}

void Core::stop() {
  if (!running_.exchange(false)) return;
  {
    std::lock_guard lock(index_mutex_);
    creation_wake_.notify_all();
  }
  if (creator_.joinable()) creator_.join();
  {
    std::lock_guard lock(index_mutex_);  // what was still to be made is not: its reservations go
    for (const Creation& c : creations_) reserved_.fetch_sub(c.bytes, std::memory_order_relaxed);
    creations_.clear();
    pending_.clear();
  }
  wake_.notify_all();
  for (auto& t : thinkers_) t.join();
  thinkers_.clear();
  {
    std::lock_guard lock(persist_mutex_);
    persist_wake_.notify_all();
  }
  if (persister_.joinable()) persister_.join();
  if (committer_.joinable()) committer_.join();
  // Commit the logs and write the final snapshot of every session.
  for (std::size_t i = 0; i < session_count_.load(); ++i) {
    commit(*slots_[i]);
    persist(*slots_[i]);
  }
  if (!options_.data_dir.empty()) spdlog::info("{} session(s) saved", session_count_.load());
}

// ---- sessions -----------------------------------------------------------

Session* Core::find(std::uint32_t id) const {
  std::lock_guard lock(index_mutex_);
  const auto it = index_.find(id);
  return it == index_.end() ? nullptr : it->second;
}

std::size_t Core::queue_capacity(const proto::Hello& hello) const noexcept {
  return std::clamp<std::size_t>(options_.queue_bytes / record_bytes(hello), 1, options_.queue_capacity);
}

std::size_t Core::reservation(const proto::Hello& hello) const noexcept {
  const std::uint32_t capacity = std::min(hello.parameters.replay_capacity, options_.max_replay_capacity);
  const std::size_t replay = ReplayBuffer::bytes_at_capacity(static_cast<int>(hello.state_size),
                                                             static_cast<int>(hello.action_size), capacity);
  const std::size_t queue = queue_capacity(hello) * record_bytes(hello);
  const std::size_t log = options_.data_dir.empty() ? 0 : ExperienceLog::kDefaultBufferBytes;
  // The weights, their last finite copy, gradients, the snapshot being encoded and its chunks.
  const NetworkShape shape = learner_shape(static_cast<int>(hello.state_size), static_cast<int>(hello.action_size),
                                           hello.parameters);
  const std::size_t network = 16 * shape.parameter_count() * sizeof(double);
  return replay + queue + log + network + (std::size_t{256} << 10);
}

bool Core::admit(std::uint32_t id, proto::Hello& hello, std::size_t& bytes, Open& why) {
  why = Open::full;
  if (session_count_.load() + pending_.size() >= slots_.size()) return false;
  // Bounded cost: what a session may cost is known from its HELLO, and is
  // checked before anything is allocated.
  bytes = reservation(hello);
  if (bytes > options_.session_memory || reserved_.load() + bytes > memory_budget_) {
    why = Open::over_budget;
    const std::uint64_t n = refused_memory_.fetch_add(1, std::memory_order_relaxed) + 1;
    if (worth_logging(n)) {
      spdlog::warn("session {}: not created: it would reserve {} MiB (a session may have {} MiB; {} of {} MiB "
                   "reserved); {} refused for memory so far",
                   id, bytes >> 20, options_.session_memory >> 20, reserved_.load() >> 20, memory_budget_ >> 20, n);
    }
    return false;
  }
  hello.parameters.replay_capacity = std::min(hello.parameters.replay_capacity, options_.max_replay_capacity);
  hello.parameter_digest = proto::parameter_digest(hello.parameters);  // as answered and written
  reserved_.fetch_add(bytes, std::memory_order_relaxed);
  return true;
}

std::unique_ptr<Session> Core::build(std::uint32_t id, const proto::Hello& hello, bool from_disk, std::size_t bytes) {
  auto session = std::make_unique<Session>(id, hello, options_, queue_capacity(hello), bytes);
  Session& s = *session;
  if (!options_.data_dir.empty()) {
    const std::string dir = session_dir(id);
    std::filesystem::create_directories(dir);
    if (!from_disk) write_hello(dir, hello);
    Snapshot snap;
    std::vector<std::string> snapshot_problems;
    std::vector<std::string> snapshots_aside;
    s.restored_from = load_newest_snapshot(dir, snap, snapshot_problems, snapshots_aside);
    for (const auto& p : snapshot_problems) spdlog::error("session {}: {}; not used", id, p);
    const bool have_snapshot = !s.restored_from.empty();
    LogRestore restore;
    s.log = std::make_unique<ExperienceLog>(
        dir, s.state_size, s.action_size, hello.parameters.replay_capacity, restore,
        [&s](std::uint64_t, std::uint32_t, std::uint64_t, const ExperienceView& e) { s.engine.learner().replay().add(e); });
    s.next_index = restore.next_index;
    for (const auto& [client, ranges] : restore.clients) {
      // From the client's lowest logged number (older ones may have rotated out of the log).
      Session::ClientMark& mark = s.clients[client];
      mark.next = ranges.front().second;
      for (std::size_t r = 1; r < ranges.size(); ++r) mark.ahead.emplace(ranges[r].first, ranges[r].second);
      s.durable[client] = mark.next;
    }
    s.damaged_records.store(restore.damaged_records);
    s.set_aside = restore.set_aside;
    s.set_aside.insert(s.set_aside.end(), snapshots_aside.begin(), snapshots_aside.end());
    if (restore.damaged_records > 0) {
      spdlog::error("session {}: {} damaged record(s) in the experience log skipped; the others restored", id,
                    restore.damaged_records);
    }
    if (restore.header_repaired) spdlog::error("session {}: the experience log's header was damaged and rewritten", id);
    for (const auto& f : restore.set_aside) spdlog::error("session {}: {} kept aside (unreadable or damaged)", id, f);
    if (have_snapshot) {
      snap.experiences = std::max(snap.experiences, restore.next_index);
      if (s.engine.learner().restore(snap) != SnapshotError::ok) {
        spdlog::warn("session {}: snapshot in {} is of another shape; starting from fresh weights", id, dir);
      } else {
        s.last_snapshot_id = snap.snapshot_id;
        s.restored_snapshot.store(snap.snapshot_id);
        s.persisted_snapshot.store(snap.snapshot_id);
      }
    } else {
      Snapshot counts = s.engine.learner().snapshot();
      counts.experiences = restore.next_index;
      s.engine.learner().restore(counts);
    }
    s.restored.store(restore.records);
    s.persisted.store(restore.next_index);
    s.torn_bytes.store(restore.torn_bytes);
    if (restore.records > 0 || have_snapshot) {
      spdlog::info("session {}: restored {} experiences (next index {}) and snapshot {}", id, restore.records,
                   restore.next_index,
                   have_snapshot ? std::to_string(snap.snapshot_id) + " from " + s.restored_from : "none");
    }
    if (restore.torn) {
      spdlog::warn("session {}: cut {} bytes of a torn or damaged record off the experience log", id,
                   restore.torn_bytes);
    }
  }
  s.accepted.store(s.next_index);
  s.snapshot_id.store(s.last_snapshot_id);
  s.engine.settle_budget();  // what was thought about before is not owed again
  return session;
}

Session* Core::install(std::unique_ptr<Session> session, bool from_disk) {
  Session* raw = session.get();
  const std::size_t slot = session_count_.load();
  slots_[slot] = std::move(session);
  index_[raw->id] = raw;
  session_count_.store(slot + 1, std::memory_order_release);
  if (!from_disk) spdlog::info("session {}: created ({} states, {} actions)", raw->id, raw->state_size, raw->action_size);
  return raw;
}

Session* Core::create(std::uint32_t id, proto::Hello hello, bool from_disk, Open& why) {
  std::size_t bytes = 0;
  if (!admit(id, hello, bytes, why)) return nullptr;
  try {
    return install(build(id, hello, from_disk, bytes), from_disk);
  } catch (...) {
    reserved_.fetch_sub(bytes, std::memory_order_relaxed);
    throw;
  }
}

void Core::creation_failed(std::uint32_t id, const char* why) {
  const std::uint64_t n = failed_creations_.fetch_add(1, std::memory_order_relaxed) + 1;
  if (worth_logging(n)) spdlog::error("session {}: cannot create: {} ({} failed so far)", id, why, n);
}

// The creation thread: makes the sessions open() queued, one at a time, outside index_mutex_,
// so that neither the receiving thread nor the thinkers wait for a disk.
void Core::creation_loop() {
  std::unique_lock lock(index_mutex_);
  while (running_.load()) {
    if (creations_.empty()) {
      creation_wake_.wait(lock);
      continue;
    }
    const Creation job = std::move(creations_.front());
    creations_.pop_front();
    lock.unlock();
    std::unique_ptr<Session> built;
    try {
      built = build(job.id, job.hello, false, job.bytes);
    } catch (const std::exception& e) {
      creation_failed(job.id, e.what());
    }
    lock.lock();
    pending_.erase(job.id);
    const bool created = built != nullptr;
    if (created) {
      install(std::move(built), false);
    } else {
      reserved_.fetch_sub(job.bytes, std::memory_order_relaxed);
    }
    if (delivery_ != nullptr) delivery_->session_opened(job.id, created);
  }
}

Core::Open Core::open(std::uint32_t id, const proto::Hello& hello) {
  std::lock_guard lock(index_mutex_);
  const auto it = index_.find(id);
  if (it == index_.end()) {
    if (const auto p = pending_.find(id); p != pending_.end()) {
      return proto::same_learner(hello, p->second) ? Open::pending : Open::wrong_shape;
    }
    Open why = Open::full;
    if (!running_.load()) {
      try {
        return create(id, hello, false, why) != nullptr ? Open::created : why;
      } catch (const std::exception& e) {
        creation_failed(id, e.what());
        return Open::failed;
      }
    }
    proto::Hello capped = hello;
    std::size_t bytes = 0;
    if (!admit(id, capped, bytes, why)) return why;
    pending_.emplace(id, capped);
    creations_.push_back({id, capped, bytes});
    creation_wake_.notify_one();
    return Open::pending;
  }
  Session& s = *it->second;
  if (!proto::same_learner(hello, s.hello)) {
    // PROTOCOL.md §4: another shape or parameters for a known session is refused.
    if (!s.warned) spdlog::warn("session {}: a client announced another shape or other parameters; refused", id);
    s.warned = true;
    return Open::wrong_shape;
  }
  return Open::known;
}

bool Core::answer(std::uint32_t id, proto::Hello& out) const {
  const Session* s = find(id);
  if (s == nullptr) return false;
  out = s->hello;
  return true;
}

std::vector<std::uint32_t> Core::sessions() const {
  std::vector<std::uint32_t> ids;
  for (std::size_t i = 0; i < session_count_.load(std::memory_order_acquire); ++i) ids.push_back(slots_[i]->id);
  return ids;
}

proto::DecodeError Core::ingest(std::uint32_t id, std::uint32_t client, const proto::ExperienceBatchView& batch,
                                std::uint64_t& accepted) {
  accepted = 0;
  Session* found = find(id);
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
      if (const Status st = check_experience(e, s.state_size, s.action_size, SanityLimits{}); st != Status::ok) {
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
  wake_.notify_one();
  return proto::DecodeError::ok;
}

void Core::forget_below(std::uint32_t id, std::uint32_t client, std::uint64_t lowest) {
  Session* s = find(id);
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
  const Session* s = find(id);
  if (s == nullptr) return 0;
  std::lock_guard lock(s->durable_mutex);
  const auto it = s->durable.find(client);
  return it == s->durable.end() ? 0 : it->second;
}

// Group commit (PROTOCOL.md §6): close the group of records logged so far, write and fsync it, and
// only then call their clients' experiences durable.

}  // namespace wirefit::server
