// The session registry: making sessions (from a HELLO on the creation thread,
// or restored before start), finding them, and what they reserve.
#include "session_registry.hpp"

#include "session.hpp"
#include "store.hpp"
#include "wirefit/server/usable_memory.hpp"

namespace wirefit::server {

SessionRegistry::SessionRegistry(const ServerOptions& o, Store& store)
    : options_(o), store_(store), memory_budget_(o.memory > 0 ? o.memory : usable_memory() / 2) {
  slots_.resize(o.max_sessions);
}

SessionRegistry::~SessionRegistry() { stop(); }

void SessionRegistry::start(Delivery& delivery) {
  {
    std::lock_guard lock(mutex_);
    if (workers_.running()) return;
    delivery_ = &delivery;
  }
  workers_.start(1, [this](int) { creation_loop(); });
}

void SessionRegistry::stop() {
  if (!workers_.stop([this] {
        std::lock_guard lock(mutex_);
        wake_.notify_all();
      })) {
    return;
  }
  std::lock_guard lock(mutex_);  // what was still to be made is not: its reservations go
  for (const Creation& c : creations_) reserved_.fetch_sub(c.bytes, std::memory_order_relaxed);
  creations_.clear();
  pending_.clear();
}

Session* SessionRegistry::find(std::uint32_t id) const {
  std::lock_guard lock(mutex_);
  const auto it = index_.find(id);
  return it == index_.end() ? nullptr : it->second;
}

std::vector<std::uint32_t> SessionRegistry::ids() const {
  std::vector<std::uint32_t> ids;
  const std::size_t n = count();
  ids.reserve(n);
  for (std::size_t i = 0; i < n; ++i) ids.push_back(slots_[i]->id);
  return ids;
}

std::size_t SessionRegistry::pending() const {
  std::lock_guard lock(mutex_);
  return pending_.size();
}

std::size_t SessionRegistry::queue_capacity(const proto::Hello& hello) const noexcept {
  return std::clamp<std::size_t>(options_.queue_bytes / record_bytes(hello), 1, options_.queue_capacity);
}

std::size_t SessionRegistry::reservation(const proto::Hello& hello) const noexcept {
  const std::uint32_t capacity = std::min(hello.parameters.replay_capacity, options_.max_replay_capacity);
  const std::size_t replay = ReplayBuffer::bytes_at_capacity(static_cast<int>(hello.state_size),
                                                             static_cast<int>(hello.action_size), capacity);
  const std::size_t queue = queue_capacity(hello) * record_bytes(hello);
  const std::size_t log = store_.keeps() ? ExperienceLog::kDefaultBufferBytes : 0;
  // The weights, their last finite copy, gradients, the snapshot being encoded and its chunks.
  const NetworkShape shape = learner_shape(static_cast<int>(hello.state_size), static_cast<int>(hello.action_size),
                                           hello.parameters);
  const std::size_t network = 16 * shape.parameter_count() * sizeof(double) +
                              training_bytes(static_cast<int>(hello.state_size), static_cast<int>(hello.action_size),
                                             hello.parameters);
  return replay + queue + log + network + (std::size_t{256} << 10);
}

bool SessionRegistry::admit(std::uint32_t id, proto::Hello& hello, std::size_t& bytes, Open& why) {
  why = Open::full;
  if (count() + pending_.size() >= slots_.size()) return false;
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

std::unique_ptr<Session> SessionRegistry::build(std::uint32_t id, const proto::Hello& hello, bool from_disk,
                                                std::size_t bytes) {
  auto session = std::make_unique<Session>(id, hello, options_, queue_capacity(hello), bytes);
  Session& s = *session;
  store_.open(s, hello, from_disk);
  s.accepted.store(s.next_index);
  s.snapshot_id.store(s.last_snapshot_id);
  s.engine.settle_budget();  // what was thought about before is not owed again
  return session;
}

Session* SessionRegistry::install(std::unique_ptr<Session> session, bool from_disk) {
  Session* raw = session.get();
  const std::size_t slot = count_.load();
  slots_[slot] = std::move(session);
  index_[raw->id] = raw;
  count_.store(slot + 1, std::memory_order_release);
  if (!from_disk) spdlog::info("session {}: created ({} states, {} actions)", raw->id, raw->state_size, raw->action_size);
  return raw;
}

Session* SessionRegistry::create(std::uint32_t id, proto::Hello hello, bool from_disk, Open& why) {
  std::size_t bytes = 0;
  if (!admit(id, hello, bytes, why)) return nullptr;
  try {
    return install(build(id, hello, from_disk, bytes), from_disk);
  } catch (...) {
    reserved_.fetch_sub(bytes, std::memory_order_relaxed);
    throw;
  }
}

Session* SessionRegistry::restore(std::uint32_t id, const proto::Hello& hello, Open& why) {
  std::lock_guard lock(mutex_);
  return create(id, hello, true, why);
}

void SessionRegistry::creation_failed(std::uint32_t id, const char* why) {
  const std::uint64_t n = failed_creations_.fetch_add(1, std::memory_order_relaxed) + 1;
  if (worth_logging(n)) spdlog::error("session {}: cannot create: {} ({} failed so far)", id, why, n);
}

// The creation thread: makes the sessions open() queued, one at a time, outside mutex_, so that
// neither the receiving thread nor the thinkers wait for a disk.
void SessionRegistry::creation_loop() {
  std::unique_lock lock(mutex_);
  while (workers_.running()) {
    if (creations_.empty()) {
      wake_.wait(lock);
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
    delivery_->session_opened(job.id, created);
  }
}

Open SessionRegistry::open(std::uint32_t id, const proto::Hello& hello) {
  std::lock_guard lock(mutex_);
  const auto it = index_.find(id);
  if (it == index_.end()) {
    if (const auto p = pending_.find(id); p != pending_.end()) {
      return proto::same_learner(hello, p->second) ? Open::pending : Open::wrong_shape;
    }
    Open why = Open::full;
    if (!workers_.running()) {  // no creation thread: made here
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
    wake_.notify_one();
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

}  // namespace wirefit::server
