// The think server's store: session directories, the HELLO and snapshot
// files, restoring every session at start, group commit of the experience
// logs and the snapshot files (PROTOCOL.md §6-7).
#include "session.hpp"

namespace wirefit::server {

std::string Core::session_dir(std::uint32_t id) const {
  return options_.data_dir + "/session-" + std::to_string(id);
}


void write_hello(const std::string& dir, const proto::Hello& hello) {
  std::vector<std::uint8_t> payload;
  proto::encode_hello(hello, payload);
  const std::string path = dir + "/session.hello";
  if (!replace_file(path, payload, false)) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
}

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

}  // namespace wirefit::server
