#include "core.hpp"

#include "prometheus.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "wirefit/parameter_json.hpp"
#include "wirefit/common/think_engine.hpp"
#include "wirefit/common/sanity.hpp"
#include "wirefit/server/disk.hpp"
#include "wirefit/server/experience_log.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit::server {

namespace {

/// The think engine of a session: what an in-process learner runs, with the
/// server's thinking options.
ThinkOptions session_think_options(const ServerOptions& o, const proto::Hello& h) {
  ThinkOptions t;
  t.think_batch = o.think_batch;
  t.max_replays_per_second = o.budgeted ? 0.0 : o.think_rate;
  t.thinks_per_experience = o.budgeted ? h.parameters.thinks : o.think_cap;  // a sentinel is resolved by the engine
  t.replay_growth = ReplayGrowth::lazy;  // memory follows what is stored, not what a HELLO asks for
  return t;
}

// One experience as the replay buffer and the queue hold it.
std::size_t record_bytes(const proto::Hello& h) noexcept {
  return ReplayBuffer::bytes_at_capacity(static_cast<int>(h.state_size), static_cast<int>(h.action_size), 1);
}

// Repeated refusals are logged at the 1st, 2nd, 4th, 8th, ... so that a flood of bad HELLOs
// cannot flood the log; `n` counts from 1.
bool worth_logging(std::uint64_t n) noexcept { return (n & (n - 1)) == 0; }

// Half the machine's memory, the default budget of all sessions together.
std::size_t half_the_memory() noexcept {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return std::size_t{4} << 30;
  return static_cast<std::size_t>(pages) / 2 * static_cast<std::size_t>(page);
}

}  // namespace

/// One learning session: a think engine (learner, replay buffer, queue,
/// divergence watch), fed by any number of clients.
/// A population's servers may train one session from different seeds
/// (ServerOptions::seed_offset): the weights' initialisation and the replay
/// sampling differ, the session's HELLO does not.
LearnerParameters with_seed_offset(LearnerParameters p, std::uint64_t offset) {
  p.seed += offset;
  return p;
}

struct Session {
  Session(std::uint32_t session_id, const proto::Hello& h, const ServerOptions& o, std::size_t queue_capacity,
          std::size_t reservation)
      : id(session_id),
        hello(h),
        state_size(static_cast<int>(h.state_size)),
        action_size(static_cast<int>(h.action_size)),
        reserved(reservation),
        engine(state_size, action_size, with_seed_offset(h.parameters, o.seed_offset), session_think_options(o, h),
               queue_capacity),
        incoming(kIngestChunk, ExperienceRecord(state_size, action_size)) {
    hello.role = 1;
  }
  /// Experiences of a datagram are handed to the engine in chunks of this
  /// many, each chunk at once (`ThinkEngine::submit_all`), so that a vetoed
  /// step's two experiences are stored before either is thought about.
  static constexpr std::size_t kIngestChunk = 16;

  const std::uint32_t id;
  proto::Hello hello;  // as the server answers it
  const int state_size, action_size;
  const std::size_t reserved;  // bytes held against ServerOptions::memory (Core::reservation)

  // Think side: guarded by `mutex` (the engine's producer side by `io_mutex`).
  std::mutex mutex;
  /// Threads waiting for `mutex` in lock_session: think threads, which take it with try_lock round
  /// after round, leave the session alone meanwhile, so that no waiter starves (std::mutex is not fair).
  std::atomic<int> waiting{0};
  ThinkEngine engine;
  ReplayRate rate{engine.options().max_replays_per_second};  // think threads only, with the session locked
  std::uint64_t replays_at_publish = ~0ULL;
  std::uint64_t stored_at_publish = ~0ULL;  // while an online scaling watches, only the stored count moves
  std::uint64_t resets_at_publish = 0;
  /// The quality figure of the weights last published (Learner::recent_error over the newest
  /// kQualitySlice experiences; NaN until known): written at publish, read by any thread.
  std::atomic<double> quality{std::numeric_limits<double>::quiet_NaN()};
  static constexpr std::size_t kQualitySlice = 256;
  std::atomic<std::uint64_t> adopted{0};  // population-based training: weights taken from a better server
  std::atomic<double> alpha{std::numeric_limits<double>::quiet_NaN()};  // the learning rate since (NaN: the HELLO's)

  // Ingest side: guarded by `io_mutex`.
  std::mutex io_mutex;
  std::vector<ExperienceRecord> incoming;  // kIngestChunk records, allocated once
  std::array<ExperienceView, kIngestChunk> incoming_views{};
  std::unique_ptr<ExperienceLog> log;
  std::uint64_t next_index = 0;     // index of the next accepted experience
  std::uint64_t last_snapshot_id = 0;
  bool warned = false;
  bool saturation_warned = false;  // think side (under `mutex`)

  // Counters, readable from any thread (the think side's are the engine's).
  std::atomic<std::uint64_t> accepted{0};       // experiences that passed the ingest checks
  // The raw reward the clients report, averaged over about the last 1,000 accepted experiences
  // (an exponential average; the dashboard's "reward"). Written under io_mutex.
  std::atomic<double> recent_reward{0.0};
  bool reward_seen = false;
  std::array<std::atomic<std::uint64_t>, status_count> rejected{};  // refused at ingest
  std::atomic<std::uint64_t> published{0}, persisted{0}, restored{0},
      torn_bytes{0}, restored_snapshot{0}, persisted_snapshot{0}, snapshot_id{0};
  std::atomic<bool> publish_due{false};

  // Per client (its sender id), by the client's own numbering (PROTOCOL.md §6): one past the highest
  // number received, and a cap on what may be called durable once the log refused one of its
  // experiences (a full buffer on a failing disk). Guarded by `io_mutex`; bounded by kMaxClients.
  struct ClientMark {
    std::uint64_t next = 0;  // every number below this was received (or given up on)
    std::map<std::uint64_t, std::uint64_t> ahead;  // ranges [first, end) received above `next`
    std::uint64_t held = ~0ULL;
    /// Ranges kept per client; beyond it the highest is forgotten (see `add`).
    static constexpr std::size_t kMaxRanges = 1024;
    bool has(std::uint64_t n) const {
      if (n < next) return true;
      auto it = ahead.upper_bound(n);
      return it != ahead.begin() && n < (--it)->second;
    }
    /// Note number n received (not had). With too many gaps the highest range is forgotten rather
    /// than a gap given up: the durable mark never passes a number that is not kept, and a resend of
    /// a forgotten one is stored again. Returns how many numbers were forgotten.
    std::uint64_t add(std::uint64_t n) {
      // n is not had (has() said so): a range of its own, merged with its neighbours.
      const auto at = ahead.emplace(n, n + 1).first;
      if (const auto after = std::next(at); after != ahead.end() && after->first == at->second) {
        at->second = after->second;
        ahead.erase(after);
      }
      if (at != ahead.begin()) {
        if (const auto before = std::prev(at); before->second == at->first) {
          before->second = at->second;
          ahead.erase(at);
        }
      }
      settle();
      std::uint64_t dropped = 0;
      if (ahead.size() > kMaxRanges) {
        const auto last = std::prev(ahead.end());
        dropped = last->second - last->first;
        ahead.erase(last);
      }
      return dropped;
    }
    /// The client can no longer send numbers below `n`: stop waiting for them.
    std::uint64_t forget_below(std::uint64_t n) {
      if (n <= next) return 0;
      std::uint64_t gaps = 0, at = next;
      while (!ahead.empty() && ahead.begin()->first < n) {
        gaps += ahead.begin()->first - at;
        at = std::max(at, ahead.begin()->second);
        next = std::max(next, ahead.begin()->second);
        ahead.erase(ahead.begin());
      }
      if (at < n) gaps += n - at;
      next = std::max(next, n);
      settle();
      return gaps;
    }
    void settle() {
      while (!ahead.empty() && ahead.begin()->first <= next) {
        next = std::max(next, ahead.begin()->second);
        ahead.erase(ahead.begin());
      }
    }
  };
  static constexpr std::size_t kMaxClients = 1024;
  std::map<std::uint32_t, ClientMark> clients;
  // What the latest commit made durable, per client: guarded by `durable_mutex`.
  mutable std::mutex durable_mutex;
  std::map<std::uint32_t, std::uint64_t> durable;
  std::atomic<std::uint64_t> duplicates{0}, missing{0}, forgotten{0}, damaged_records{0}, snapshot_errors{0};
  std::atomic<bool> snapshot_failing{false};
  std::string restored_from;  // the snapshot file a restore used ("" none); set before threads run
  std::vector<std::string> set_aside;  // files a restore moved aside; set before threads run

  /// Refusals at ingest and by the learner, by Status.
  std::uint64_t refused(std::size_t reason) const noexcept {
    return rejected[reason].load() + engine.counters().refused[reason];
  }
};

Core::Core(const ServerOptions& o) : options_(o), memory_budget_(o.memory > 0 ? o.memory : half_the_memory()) {
  slots_.resize(o.max_sessions);
  think_threads_ = o.think_threads;
  if (think_threads_ == 0) {
    think_threads_ = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) - 1);
  }
  if (!o.data_dir.empty()) restore_all();
}

namespace {

// The data directory must take a file, its fsync and a rename now, or the server cannot keep what it
// acknowledges: refuse to start rather than run without persistence (exit status 1).
void probe_data_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("the data directory " + dir + " cannot be created: " + ec.message());
  const std::string probe = dir + "/.wirefit-probe";
  const std::uint8_t byte = 0;
  if (!replace_file(probe, std::span<const std::uint8_t>(&byte, 1), false)) {
    throw std::runtime_error("the data directory " + dir + " cannot be written: " + std::strerror(errno));
  }
  disk().unlink(probe.c_str());
}

}  // namespace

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

std::string Core::session_dir(std::uint32_t id) const {
  return options_.data_dir + "/session-" + std::to_string(id);
}

namespace {

void write_hello(const std::string& dir, const proto::Hello& hello) {
  std::vector<std::uint8_t> payload;
  proto::encode_hello(hello, payload);
  const std::string path = dir + "/session.hello";
  if (!replace_file(path, payload, false)) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
}

/// The newest snapshot that decodes: `snapshot.bin`, else the one kept before it. Returns the file
/// used ("" when neither). A damaged file is moved aside (`set_aside`), so that it never becomes the
/// kept previous one; `problems` says why each was passed over.
std::string load_newest_snapshot(const std::string& dir, Snapshot& out, std::vector<std::string>& problems,
                                 std::vector<std::string>& set_aside) {
  for (const std::string name : {"snapshot.bin", "snapshot.bin.1"}) {
    const std::string path = dir + "/" + name;
    if (!file_exists(path)) continue;
    const SnapshotError e = load_snapshot(path, out);
    if (e == SnapshotError::ok) return name;
    problems.push_back(name + " is damaged (" + std::string(to_string(e)) + ")");
    if (const std::string to = move_aside(path, "damaged"); !to.empty()) set_aside.push_back(to);
  }
  return {};
}

}  // namespace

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

void Core::restore_all() {
  probe_data_dir(options_.data_dir);
  for (const auto& entry : std::filesystem::directory_iterator(options_.data_dir)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory() || name.rfind("session-", 0) != 0) continue;
    std::uint32_t id = 0;
    const auto [end, ec] = std::from_chars(name.c_str() + 8, name.c_str() + name.size(), id);
    if (ec != std::errc() || *end != '\0') {
      spdlog::warn("{}: not a session directory; ignored", entry.path().string());
      continue;
    }
    std::ifstream f(entry.path() / "session.hello", std::ios::binary);
    const std::vector<std::uint8_t> payload((std::istreambuf_iterator<char>(f)), {});
    proto::Hello hello;
    if (proto::decode_hello(payload, hello) != proto::DecodeError::ok) {
      spdlog::error("{}: no usable session.hello; session not restored", entry.path().string());
      continue;
    }
    try {
      std::lock_guard lock(index_mutex_);
      Open why = Open::full;
      if (create(id, hello, true, why) == nullptr) {
        spdlog::error("session {}: not restored: {}", id,
                      why == Open::full ? "too many sessions" : "over the memory budget (--memory-mb, --session-memory-mb)");
      }
    } catch (const std::exception& e) {
      spdlog::error("session {}: not restored: {}", id, e.what());
    }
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
bool Core::commit(Session& s) {
  if (!s.log) return true;
  std::map<std::uint32_t, std::uint64_t> marks;
  {
    std::lock_guard lock(s.io_mutex);
    s.log->seal();
    for (const auto& [client, mark] : s.clients) marks.emplace(client, std::min(mark.next, mark.held));
  }
  const bool was_failing = s.log->failing();
  if (!s.log->commit()) {
    if (!was_failing) {
      spdlog::error("session {}: cannot write its experience log ({}); acknowledging nothing new and retrying",
                    s.id, std::strerror(s.log->last_errno()));
    }
    return false;
  }
  if (was_failing) spdlog::info("session {}: its experience log is written again", s.id);
  s.persisted.store(s.log->durable());
  bool advanced = false;
  {
    std::lock_guard lock(s.durable_mutex);
    for (const auto& [client, mark] : marks) {
      auto& d = s.durable[client];
      if (mark > d) d = mark, advanced = true;
    }
  }
  if (advanced && delivery_ != nullptr) delivery_->durable_soon(s.id);
  return true;
}

void Core::commit_loop() {
  while (running_.load(std::memory_order_acquire)) {
    std::this_thread::sleep_for(options_.commit_interval);
    for (std::size_t i = 0; i < session_count_.load(std::memory_order_acquire); ++i) commit(*slots_[i]);
  }
}

// Write the snapshot file (the log is the commit thread's). The previous one is kept as
// snapshot.bin.1, so that a damaged newest one still leaves good weights (SnapshotError on load).
namespace {

// `s.mutex` for anyone but a think thread (publishing, persisting): see Session::waiting.
std::unique_lock<std::mutex> lock_session(Session& s) {
  s.waiting.fetch_add(1, std::memory_order_relaxed);
  std::unique_lock lock(s.mutex);
  s.waiting.fetch_sub(1, std::memory_order_relaxed);
  return lock;
}

}  // namespace

void Core::persist(Session& s) {
  if (!s.log) return;
  std::uint64_t snapshot_id = 0;
  {
    std::lock_guard lock(s.io_mutex);
    snapshot_id = s.last_snapshot_id;
  }
  Snapshot snap;
  {
    const auto lock = lock_session(s);
    snap = s.engine.learner().snapshot();
  }
  snap.snapshot_id = snapshot_id;
  if (!replace_file(session_dir(s.id) + "/snapshot.bin", encode_snapshot(snap), true)) {
    s.snapshot_errors.fetch_add(1, std::memory_order_relaxed);
    if (!s.snapshot_failing.exchange(true)) {
      spdlog::error("session {}: cannot write its snapshot ({}); retrying", s.id, std::strerror(errno));
    }
  } else {
    if (s.snapshot_failing.exchange(false)) spdlog::info("session {}: its snapshot is written again", s.id);
    s.persisted_snapshot.store(snap.snapshot_id);
  }
}

bool Core::healthy(std::string& why) const {
  why.clear();
  for (std::size_t i = 0; i < session_count_.load(std::memory_order_acquire); ++i) {
    const Session& s = *slots_[i];
    if (s.log && s.log->failing()) {
      why += "session " + std::to_string(s.id) + ": experience log: " + std::strerror(s.log->last_errno()) + "; ";
    }
    if (s.snapshot_failing.load()) why += "session " + std::to_string(s.id) + ": snapshot cannot be written; ";
  }
  return why.empty();
}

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

// ---- reporting ------------------------------------------------------------------

void Core::write_metrics(std::ostream& m) const {
  const std::size_t n = session_count_.load(std::memory_order_acquire);
  prometheus::family(m, "wirefit_sessions", "gauge", "sessions");
  m << "wirefit_sessions " << n << '\n';
  prometheus::family(m, "wirefit_memory_budget_bytes", "gauge", "memory all sessions may reserve");
  m << "wirefit_memory_budget_bytes " << memory_budget_ << '\n';
  prometheus::family(m, "wirefit_memory_reserved_bytes", "gauge", "memory the sessions reserve");
  m << "wirefit_memory_reserved_bytes " << reserved_.load() << '\n';
  prometheus::family(m, "wirefit_sessions_refused_memory_total", "counter",
                     "HELLOs that would have created a session over the memory budget");
  m << "wirefit_sessions_refused_memory_total " << refused_memory_.load() << '\n';
  struct Field {
    const char* name;
    const char* type;
    const char* help;
    std::atomic<std::uint64_t> Session::*field;
  };
  static const Field fields[] = {
      {"wirefit_session_experiences_total", "counter", "experiences accepted", &Session::accepted},
      {"wirefit_session_snapshots_total", "counter", "snapshots published", &Session::published},
      {"wirefit_session_persisted_experiences", "gauge", "experiences on disk (fsynced)", &Session::persisted},
      {"wirefit_session_duplicates_total", "counter", "resent experiences the session had already",
       &Session::duplicates},
      {"wirefit_session_missing_total", "counter",
       "experiences a client numbered that never arrived and it can no longer send", &Session::missing},
      {"wirefit_session_forgotten_total", "counter",
       "experiences received ahead of too many gaps whose receipt was forgotten (a resend stores them again)",
       &Session::forgotten},
      {"wirefit_session_damaged_records_total", "counter", "damaged experience-log records skipped on restore",
       &Session::damaged_records},
      {"wirefit_session_snapshot_errors_total", "counter", "snapshot files that could not be written",
       &Session::snapshot_errors},
  };
  const auto id = [this](std::size_t i) { return slots_[i]->id; };
  for (const auto& f : fields) {
    prometheus::per_session(m, f.name, f.type, f.help, n, id,
                            [&](std::size_t i) { return ((*slots_[i]).*f.field).load(); });
  }
  struct EngineField {
    const char* name;
    const char* help;
    std::uint64_t ThinkCounters::*field;
  };
  static const EngineField engine_fields[] = {
      {"wirefit_session_stored_total", "experiences stored in the replay buffer", &ThinkCounters::stored},
      {"wirefit_session_replay_overwritten_total",
       "stored experiences overwritten, oldest first, by a full replay buffer", &ThinkCounters::replay_overwritten},
      {"wirefit_session_thinks_total", "experience replays", &ThinkCounters::replays},
      {"wirefit_session_divergence_resets_total", "weight resets after divergence",
       &ThinkCounters::divergence_resets},
      {"wirefit_session_nonfinite_restores_total",
       "training rounds that left a weight non-finite, undone (nothing non-finite is published)",
       &ThinkCounters::nonfinite_restores},
      {"wirefit_session_rewards_saturated_total",
       "stored experiences whose reward the transform (Eq 3.6) saturates, |r| > 2", &ThinkCounters::rewards_saturated},
      {"wirefit_session_queue_dropped_total", "experiences dropped from a full queue", &ThinkCounters::queue_dropped},
  };
  for (const auto& f : engine_fields) {
    prometheus::per_session(m, f.name, "counter", f.help, n, id,
                            [&](std::size_t i) { return slots_[i]->engine.counters().*f.field; });
  }
  prometheus::per_session(m, "wirefit_session_replay_bytes", "gauge", "memory the replay buffer holds", n, id,
                          [&](std::size_t i) { return slots_[i]->engine.counters().replay_bytes; });
  struct LogField {
    const char* name;
    const char* help;
    std::uint64_t (ExperienceLog::*get)() const noexcept;
  };
  static const LogField log_fields[] = {
      {"wirefit_session_log_errors_total", "experience-log writes, fsyncs or renames that failed", &ExperienceLog::errors},
      {"wirefit_session_log_refused_total", "experiences not logged: the write buffer was full on a failing disk",
       &ExperienceLog::refused},
  };
  for (const auto& f : log_fields) {
    prometheus::per_session(m, f.name, "counter", f.help, n, id, [&](std::size_t i) {
      return slots_[i]->log ? ((*slots_[i]->log).*f.get)() : std::uint64_t{0};
    });
  }
  prometheus::per_session(m, "wirefit_session_can_persist", "gauge", "1 while the session's log and snapshot are written",
                          n, id, [&](std::size_t i) {
                            const Session& s = *slots_[i];
                            return std::uint64_t{!(s.log && s.log->failing()) && !s.snapshot_failing.load()};
                          });
  prometheus::family(m, "wirefit_session_experiences_rejected_total", "counter", "experiences refused, by reason");
  for (std::size_t i = 0; i < n; ++i) {
    for (int r = 1; r < status_count; ++r) {
      if (const auto v = slots_[i]->refused(static_cast<std::size_t>(r))) {
        m << "wirefit_session_experiences_rejected_total{session=\"" << slots_[i]->id << "\",reason=\""
          << to_string(static_cast<Status>(r)) << "\"} " << v << '\n';
      }
    }
  }
}

nlohmann::json Core::status() const {
  nlohmann::json sessions = nlohmann::json::array();
  const std::size_t n = session_count_.load(std::memory_order_acquire);
  for (std::size_t i = 0; i < n; ++i) {
    const Session& s = *slots_[i];
    const ThinkCounters c = s.engine.counters();
    nlohmann::json rejected = nlohmann::json::object();
    for (int r = 1; r < status_count; ++r) {
      if (const auto v = s.refused(static_cast<std::size_t>(r))) {
        rejected[std::string(to_string(static_cast<Status>(r)))] = v;
      }
    }
    sessions.push_back({{"session", s.id}, {"state_size", s.state_size}, {"action_size", s.action_size},
                        {"hidden", s.hello.parameters.hidden}, {"wires", s.hello.parameters.wires},
                        {"parameter_digest", s.hello.parameter_digest},
                        {"experiences", s.accepted.load()}, {"stored", c.stored},
                        {"replay_overwritten", c.replay_overwritten},
                        {"thinks", c.replays}, {"snapshot_id", s.snapshot_id.load()},
                        {"snapshots", s.published.load()}, {"divergence_resets", c.divergence_resets},
                        {"quality", std::isnan(s.quality.load()) ? nlohmann::json(nullptr) : nlohmann::json(s.quality.load())},
                        {"pbt_adopted", s.adopted.load()},
                        {"alpha", std::isnan(s.alpha.load()) ? s.hello.parameters.alpha : s.alpha.load()},
                        {"nonfinite_restores", c.nonfinite_restores},
                        {"rewards_saturated", c.rewards_saturated},
                        {"memory_reserved_bytes", s.reserved}, {"replay_bytes", c.replay_bytes},
                        {"recent_reward", s.recent_reward.load(std::memory_order_relaxed)},
                        {"queue_dropped", c.queue_dropped}, {"rejected", rejected},
                        {"parameters", parameter_record_json(s.hello.parameters)},
                        {"persisted", s.persisted.load()}, {"restored_experiences", s.restored.load()},
                        {"restored_snapshot_id", s.restored_snapshot.load()},
                        {"persisted_snapshot_id", s.persisted_snapshot.load()},
                        {"torn_bytes", s.torn_bytes.load()},
                        {"duplicates", s.duplicates.load()}, {"missing", s.missing.load()},
                        {"forgotten", s.forgotten.load()},
                        {"damaged_records", s.damaged_records.load()},
                        {"restored_snapshot_file", s.restored_from}, {"set_aside", s.set_aside},
                        {"log_errors", s.log ? s.log->errors() : 0}, {"log_refused", s.log ? s.log->refused() : 0},
                        {"health", !(s.log && s.log->failing()) && !s.snapshot_failing.load()
                                       ? std::string("ok")
                                       : std::string("cannot persist") +
                                             (s.log && s.log->failing()
                                                  ? std::string(": ") + std::strerror(s.log->last_errno())
                                                  : std::string())}});
  }
  return sessions;
}

}  // namespace wirefit::server
