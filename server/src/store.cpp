// The think server's store: session directories, the HELLO and snapshot
// files, restoring every session at start, group commit of the experience
// logs and the snapshot files (PROTOCOL.md §6-7).
#include "store.hpp"

#include "session.hpp"
#include "session_registry.hpp"

namespace wirefit::server {

namespace {

void write_hello(const std::string& dir, const proto::Hello& hello) {
  std::vector<std::uint8_t> payload;
  proto::encode_hello(hello, payload);
  const std::string path = dir + "/session.hello";
  if (!replace_file(path, payload, false)) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
}

// The newest snapshot that decodes: `snapshot.bin`, else the one kept before it. Returns the file
// used ("" when neither). A damaged file is moved aside (`set_aside`), so that it never becomes the
// kept previous one; `problems` says why each was passed over.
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

// The data directory must take a file, its fsync and a rename now, or the server cannot keep what it
// acknowledges: refuse to start rather than run without persistence (exit status 1). A full one
// (ENOSPC, EDQUOT) is a fault that passes: the server starts, restores what is there and serves,
// says "cannot persist" (/healthz 503, /status health) and acknowledges nothing as durable until
// its writes succeed again, as when the disk fills while it runs.
void probe_data_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("the data directory " + dir + " cannot be created: " + ec.message());
  const std::string probe = dir + "/.wirefit-probe";
  const std::uint8_t byte = 0;
  if (!replace_file(probe, std::span<const std::uint8_t>(&byte, 1), false)) {
    const int error = errno;
    disk().unlink(probe.c_str());
    if (error == ENOSPC || error == EDQUOT) {
      spdlog::error("the data directory {} is full ({}): serving, but nothing is acknowledged as durable "
                    "until space is freed",
                    dir, std::strerror(error));
      return;
    }
    throw std::runtime_error("the data directory " + dir + " cannot be written: " + std::strerror(error));
  }
  disk().unlink(probe.c_str());
}

}  // namespace

Store::Store(const ServerOptions& o) : options_(o) {}

Store::~Store() { stop(); }

std::string Store::session_dir(std::uint32_t id) const {
  return options_.data_dir + "/session-" + std::to_string(id);
}

void Store::restore_all(SessionRegistry& registry) {
  if (!keeps()) return;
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
      Open why = Open::full;
      if (registry.restore(id, hello, why) == nullptr) {
        spdlog::error("session {}: not restored: {}", id,
                      why == Open::full ? "too many sessions" : "over the memory budget (--memory-mb, --session-memory-mb)");
      }
    } catch (const std::exception& e) {
      spdlog::error("session {}: not restored: {}", id, e.what());
    }
  }
}

void Store::open(Session& s, const proto::Hello& hello, bool from_disk) const {
  if (!keeps()) return;
  const std::uint32_t id = s.id;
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

void Store::start(const SessionRegistry& registry, Delivery& delivery) {
  if (workers_.running() || !keeps()) return;
  registry_ = &registry;
  delivery_ = &delivery;
  // Thread 0 commits every session's log each commit interval, thread 1 writes its snapshot each
  // persist interval, until stop.
  workers_.start(2, [this](int which) {
    const std::chrono::microseconds interval =
        which == 0 ? options_.commit_interval : std::chrono::microseconds(options_.persist_interval);
    std::unique_lock held(mutex_);
    while (workers_.running()) {
      wake_.wait_for(held, interval);
      if (!workers_.running()) break;
      held.unlock();
      const std::size_t n = registry_->count();
      for (std::size_t i = 0; i < n; ++i) {
        if (which == 0) {
          commit(registry_->at(i));
        } else {
          persist(registry_->at(i));
        }
      }
      held.lock();
    }
  });
}

void Store::stop() {
  if (!workers_.stop([this] {
        std::lock_guard lock(mutex_);
        wake_.notify_all();
      })) {
    return;
  }
  // Commit the logs and write the final snapshot of every session.
  const std::size_t n = registry_->count();
  for (std::size_t i = 0; i < n; ++i) {
    commit(registry_->at(i));
    persist(registry_->at(i));
  }
  spdlog::info("{} session(s) saved", n);
}

bool Store::commit(Session& s) {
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

// Write the snapshot file (the log is the commit thread's). The previous one is kept as
// snapshot.bin.1, so that a damaged newest one still leaves good weights (SnapshotError on load).
void Store::persist(Session& s) {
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

bool Store::healthy(const SessionRegistry& registry, std::string& why) const {
  why.clear();
  const std::size_t n = registry.count();
  for (std::size_t i = 0; i < n; ++i) {
    const Session& s = registry.at(i);
    if (s.log && s.log->failing()) {
      why += "session " + std::to_string(s.id) + ": experience log: " + std::strerror(s.log->last_errno()) + "; ";
    }
    if (s.snapshot_failing.load()) why += "session " + std::to_string(s.id) + ": snapshot cannot be written; ";
  }
  return why.empty();
}

}  // namespace wirefit::server
