#include "wirefit/server/server.hpp"

#include <pthread.h>
#include <sched.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <atomic>
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it
#include <boost/asio.hpp>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <unordered_map>
#include <vector>

#include "http.hpp"
#include "wirefit/common/divergence.hpp"
#include "wirefit/common/experience_queue.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/common/sanity.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/proto/endpoint.hpp"
#include "wirefit/server/experience_log.hpp"

namespace wirefit::server {

namespace asio = boost::asio;
using asio::ip::udp;
using Clock = std::chrono::steady_clock;

std::string ServerOptions::validate() const {
  proto::Endpoint e;
  std::string_view l = listen;
  if (l.substr(0, 6) == "udp://") l.remove_prefix(6);
  if (std::string p = proto::parse_host_port(l, e); !p.empty()) return "--listen: " + p;
  if (!http.empty()) {
    if (std::string p = proto::parse_host_port(http, e); !p.empty()) return "--http: " + p;
  }
  if (think_threads < 0) return "think threads must be non-negative";
  if (think_batch < 1) return "think batch must be positive";
  if (publish_interval.count() < 1 || heartbeat_interval.count() < 1 || persist_interval.count() < 1) {
    return "intervals must be at least 1 ms";
  }
  if (max_sessions < 1 || max_clients_per_session < 1 || queue_capacity < 1 || max_replay_capacity < 1) {
    return "limits must be positive";
  }
  if (chunk_bytes < 64 || chunk_bytes + proto::kOverhead + proto::kChunkHeaderSize > proto::kMaxDatagram) {
    return "chunk bytes must be in [64, " +
           std::to_string(proto::kMaxDatagram - proto::kOverhead - proto::kChunkHeaderSize) + "]";
  }
  if (max_datagram < proto::kOverhead || max_datagram > proto::kMaxDatagram) {
    return "max datagram must be in [32, 65507]";
  }
  return {};
}

namespace {

std::int64_t now_ns() { return Clock::now().time_since_epoch().count(); }

struct ClientEntry {
  udp::endpoint endpoint;
  std::uint32_t sender = 0;
  std::int64_t heard_ns = 0;
  std::uint64_t next_sequence = 0;
  std::uint64_t datagrams = 0;
  std::uint64_t experiences = 0;      // accepted from this client
  std::uint64_t acked = 0;            // of those, how many acked_snapshot was trained on
  std::uint64_t acked_snapshot = 0;
};

/// One learning session: a learner and its replay buffer, fed by any number of clients.
struct Session {
  Session(std::uint32_t session_id, const proto::Hello& h, std::size_t queue_capacity)
      : id(session_id),
        hello(h),
        state_size(static_cast<int>(h.state_size)),
        action_size(static_cast<int>(h.action_size)),
        learner(state_size, action_size, h.parameters),
        monitor(h.parameters.divergence),
        queue(state_size, action_size, queue_capacity),
        scratch(state_size, action_size),
        greedy(static_cast<std::size_t>(action_size)) {
    hello.role = 1;
  }

  const std::uint32_t id;
  proto::Hello hello;  // as the server answers it
  const int state_size, action_size;

  // Think side: guarded by `mutex`.
  std::mutex mutex;
  Learner learner;
  DivergenceMonitor monitor;
  ExperienceQueue queue;       // producer: I/O thread; consumer: holder of `mutex`
  ExperienceRecord scratch;
  std::vector<double> greedy;
  std::uint64_t budget = 0;    // replays allowed (budgeted mode)
  std::uint64_t replays_at_publish = ~0ULL;
  std::uint64_t resets_at_publish = 0;

  // I/O side.
  std::vector<ClientEntry> clients;
  std::unique_ptr<ExperienceLog> log;
  std::uint64_t next_index = 0;     // index of the next accepted experience
  std::uint64_t last_snapshot_id = 0;
  std::vector<std::uint8_t> encoded;

  // Counters, readable from any thread.
  std::atomic<std::uint64_t> accepted{0};       // experiences that passed the checks
  std::array<std::atomic<std::uint64_t>, status_count> rejected{};
  std::atomic<std::uint64_t> stored{0}, replays{0}, resets{0}, published{0}, datagrams{0},
      lost{0}, reordered{0}, client_count{0}, persisted{0}, restored{0}, torn_bytes{0},
      restored_snapshot{0}, persisted_snapshot{0}, snapshot_id{0};
  std::atomic<bool> publish_due{false};
};

}  // namespace

class Server::Impl {
 public:
  explicit Impl(const ServerOptions& o)
      : options_(o), socket_(io_), publish_timer_(io_), heartbeat_timer_(io_), persist_timer_(io_) {
    if (const std::string problem = o.validate(); !problem.empty()) throw std::invalid_argument(problem);
    server_id_ = o.server_id;
    while (server_id_ == 0) server_id_ = std::random_device{}();
    slots_.resize(o.max_sessions);
    proto::Endpoint e;
    std::string_view l = o.listen;
    if (l.substr(0, 6) == "udp://") l.remove_prefix(6);
    proto::parse_host_port(l, e);
    boost::system::error_code ec;
    const auto address = asio::ip::make_address(e.host == "localhost" ? "127.0.0.1" : e.host, ec);
    if (ec) throw std::runtime_error("--listen: '" + e.host + "' is not an IP address");
    socket_.open(address.is_v6() ? udp::v6() : udp::v4());
    socket_.set_option(asio::socket_base::receive_buffer_size(1 << 23));
    socket_.bind(udp::endpoint(address, e.port), ec);
    if (ec) throw std::runtime_error("cannot bind udp://" + o.listen + ": " + ec.message());
    socket_.non_blocking(true);
    port_ = socket_.local_endpoint().port();
    if (!o.data_dir.empty()) restore_all();
    if (!o.http.empty()) {
      proto::Endpoint h;
      proto::parse_host_port(o.http, h);
      http_ = std::make_unique<HttpServer>(h.host == "localhost" ? "127.0.0.1" : h.host, h.port,
                                           [this](const std::string& target, std::string& type,
                                                  std::string& body) { return route(target, type, body); });
    }
    int threads = o.think_threads;
    if (threads == 0) threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) - 1);
    think_threads_ = threads;
  }

  ~Impl() { stop(); }

  void start() {
    if (running_.exchange(true)) return;
    receive();
    on_publish_timer({});
    on_heartbeat_timer({});
    on_persist_timer({});
    io_thread_ = std::thread([this] { io_.run(); });
    for (int t = 0; t < think_threads_; ++t) {
      thinkers_.emplace_back([this, t] { think_loop(t); });
      // §5.2: thinking runs below the I/O thread so that ingest is never starved.
      sched_param param{};
      pthread_setschedparam(thinkers_.back().native_handle(), SCHED_IDLE, &param);
    }
    if (http_) http_->start();
    spdlog::info("wirefit-server {:08x} listening on udp {}:{}{}, {} think thread(s){}", server_id_,
                 socket_.local_endpoint().address().to_string(), udp_port(),
                 http_ ? ", http port " + std::to_string(http_->port()) : std::string(),
                 think_threads_, options_.budgeted ? ", budgeted thinking" : "");
  }

  void stop() {
    if (!running_.exchange(false)) return;
    wake_.notify_all();
    for (auto& t : thinkers_) t.join();
    thinkers_.clear();
    if (http_) http_->stop();
    asio::post(io_, [this] { io_.stop(); });
    io_thread_.join();
    // Flush and write the final snapshot of every session.
    for (std::size_t i = 0; i < session_count_.load(); ++i) persist(*slots_[i]);
    spdlog::info("wirefit-server stopped: {} session(s) saved", session_count_.load());
  }

  std::uint16_t udp_port() const { return port_; }
  std::uint16_t http_port() const { return http_ ? http_->port() : 0; }

  std::string metrics() const;
  std::string status() const;

 private:
  // ---- sessions ---------------------------------------------------------
  Session* find(std::uint32_t id) {
    const auto it = index_.find(id);
    return it == index_.end() ? nullptr : it->second;
  }

  std::string session_dir(std::uint32_t id) const {
    return options_.data_dir + "/session-" + std::to_string(id);
  }

  Session* create(std::uint32_t id, proto::Hello hello, bool from_disk) {
    if (session_count_.load() >= slots_.size()) return nullptr;
    hello.parameters.replay_capacity = std::min(hello.parameters.replay_capacity, options_.max_replay_capacity);
    auto session = std::make_unique<Session>(id, hello, options_.queue_capacity);
    Session& s = *session;
    if (!options_.data_dir.empty()) {
      const std::string dir = session_dir(id);
      std::filesystem::create_directories(dir);
      if (!from_disk) write_hello(dir, hello);
      Snapshot snap;
      const bool have_snapshot = load_snapshot(dir + "/snapshot.bin", snap) == SnapshotError::ok;
      LogRestore restore;
      s.log = std::make_unique<ExperienceLog>(
          dir, s.state_size, s.action_size, hello.parameters.replay_capacity, restore,
          [&s](std::uint64_t, const ExperienceView& e) { s.learner.replay().add(e); });
      s.next_index = restore.next_index;
      if (have_snapshot) {
        snap.experiences = std::max(snap.experiences, restore.next_index);
        if (s.learner.restore(snap) != SnapshotError::ok) {
          spdlog::warn("session {}: snapshot in {} is of another shape; starting from fresh weights", id, dir);
        } else {
          s.last_snapshot_id = snap.snapshot_id;
          s.restored_snapshot.store(snap.snapshot_id);
        }
      } else {
        Snapshot counts = s.learner.snapshot();
        counts.experiences = restore.next_index;
        s.learner.restore(counts);
      }
      s.restored.store(restore.records);
      s.persisted.store(restore.next_index);
      s.torn_bytes.store(restore.torn_bytes);
      if (restore.records > 0 || have_snapshot) {
        spdlog::info("session {}: restored {} experiences (next index {}) and snapshot {}", id,
                     restore.records, restore.next_index, have_snapshot ? std::to_string(snap.snapshot_id) : "none");
      }
      if (restore.torn) {
        spdlog::warn("session {}: cut {} bytes of a torn or damaged record off the experience log", id,
                     restore.torn_bytes);
      }
    }
    s.accepted.store(s.next_index);
    s.stored.store(s.learner.counters().experiences_stored);
    s.replays.store(s.learner.counters().replays);
    s.resets.store(s.learner.counters().divergence_resets);
    s.snapshot_id.store(s.last_snapshot_id);
    if (options_.budgeted) s.budget = s.learner.counters().replays;
    Session* raw = session.get();
    const std::size_t slot = session_count_.load();
    slots_[slot] = std::move(session);
    index_[id] = raw;
    session_count_.store(slot + 1, std::memory_order_release);
    if (!from_disk) spdlog::info("session {}: created ({} states, {} actions)", id, s.state_size, s.action_size);
    return raw;
  }

  static void write_hello(const std::string& dir, const proto::Hello& hello) {
    std::vector<std::uint8_t> payload;
    proto::encode_hello(hello, payload);
    const std::string path = dir + "/session.hello", tmp = path + ".tmp";
    {
      std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
      f.write(reinterpret_cast<const char*>(payload.data()), static_cast<std::streamsize>(payload.size()));
      if (!f) throw std::runtime_error("cannot write " + tmp);
    }
    std::filesystem::rename(tmp, path);
  }

  void restore_all() {
    std::filesystem::create_directories(options_.data_dir);
    for (const auto& entry : std::filesystem::directory_iterator(options_.data_dir)) {
      const std::string name = entry.path().filename().string();
      if (!entry.is_directory() || name.rfind("session-", 0) != 0) continue;
      std::uint32_t id = 0;
      const char* digits = name.c_str() + 8;
      const auto [end, ec] = std::from_chars(digits, name.c_str() + name.size(), id);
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
        if (create(id, hello, true) == nullptr) spdlog::error("session {}: too many sessions to restore", id);
      } catch (const std::exception& e) {
        spdlog::error("session {}: not restored: {}", id, e.what());
      }
    }
  }

  // Flush the log and write the snapshot file (I/O thread, or after it stopped).
  void persist(Session& s) {
    if (!s.log) return;
    s.log->flush();
    s.persisted.store(s.next_index - (s.log->appended() - s.log->flushed()));
    Snapshot snap;
    {
      std::lock_guard lock(s.mutex);
      snap = s.learner.snapshot();
    }
    snap.snapshot_id = s.last_snapshot_id;
    if (save_snapshot(session_dir(s.id) + "/snapshot.bin", snap) != SnapshotError::ok) {
      spdlog::error("session {}: cannot write its snapshot", s.id);
    } else {
      s.persisted_snapshot.store(snap.snapshot_id);
    }
  }

  // ---- receiving ----------------------------------------------------------
  void receive() {
    socket_.async_receive_from(asio::buffer(buffer_), from_,
                               [this](const boost::system::error_code& ec, std::size_t n) {
                                 if (ec == asio::error::operation_aborted) return;
                                 if (!ec) {
                                   handle(std::span(buffer_.data(), n));
                                 } else if (ec == asio::error::message_size) {
                                   reject(proto::DecodeError::oversize);
                                 }
                                 receive();
                               });
  }

  void reject(proto::DecodeError e) { rejected_[static_cast<std::size_t>(e)].fetch_add(1, std::memory_order_relaxed); }

  ClientEntry* client_of(Session& s, std::uint32_t sender) {
    for (ClientEntry& c : s.clients) {
      if (c.sender == sender && c.endpoint == from_) return &c;
    }
    if (s.clients.size() >= options_.max_clients_per_session) {
      // Replace the client heard from least recently if it has gone quiet.
      auto oldest = std::min_element(s.clients.begin(), s.clients.end(),
                                     [](const auto& a, const auto& b) { return a.heard_ns < b.heard_ns; });
      if (now_ns() - oldest->heard_ns < timeout_ns()) return nullptr;
      *oldest = ClientEntry{from_, sender};
      return &*oldest;
    }
    s.clients.push_back(ClientEntry{from_, sender});
    s.client_count.store(s.clients.size());
    return &s.clients.back();
  }

  // A valid datagram from a client: liveness, and sequence gaps (over all of
  // its datagrams) estimate the datagrams lost on the way.
  void heard(Session& s, ClientEntry& c, std::uint64_t sequence) {
    c.heard_ns = now_ns();
    if (c.datagrams > 0 && sequence > c.next_sequence) {
      s.lost.fetch_add(sequence - c.next_sequence, std::memory_order_relaxed);
    } else if (c.datagrams > 0 && sequence < c.next_sequence) {
      s.reordered.fetch_add(1, std::memory_order_relaxed);
    }
    c.next_sequence = std::max(c.next_sequence, sequence + 1);
    ++c.datagrams;
  }

  std::int64_t timeout_ns() const {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(options_.client_timeout).count();
  }

  void handle(std::span<const std::uint8_t> bytes) {
    received_.fetch_add(1, std::memory_order_relaxed);
    proto::DatagramView d;
    if (const auto e = proto::decode_datagram(bytes, d, options_.max_datagram); e != proto::DecodeError::ok) {
      return reject(e);
    }
    Session* s = find(d.header.session);
    if (d.header.type == proto::MessageType::hello) {
      proto::Hello hello;
      if (const auto e = proto::decode_hello(d.payload, hello); e != proto::DecodeError::ok) return reject(e);
      if (hello.role != 0) return reject(proto::DecodeError::malformed);
      if (s == nullptr) {
        try {
          s = create(d.header.session, hello, false);
        } catch (const std::exception& ex) {
          spdlog::error("session {}: cannot create: {}", d.header.session, ex.what());
        }
        if (s == nullptr) {
          sessions_refused_.fetch_add(1, std::memory_order_relaxed);
          return reject(proto::DecodeError::unknown_session);
        }
      } else if (hello.state_size != s->hello.state_size || hello.action_size != s->hello.action_size ||
                 hello.parameter_digest != s->hello.parameter_digest) {
        // PROTOCOL.md §4: another shape or parameters for a known session is refused.
        warn_once(*s, "a client announced another shape or other parameters; refused (wrong_shape)");
        return reject(proto::DecodeError::wrong_shape);
      }
      ClientEntry* c = client_of(*s, d.header.sender);
      if (c == nullptr) return reject(proto::DecodeError::unknown_session);
      heard(*s, *c, d.header.sequence);
      send_to(*s, proto::MessageType::hello, hello_payload(*s), c->endpoint);
      return;
    }
    if (s == nullptr) return reject(proto::DecodeError::unknown_session);
    switch (d.header.type) {
      case proto::MessageType::experience_batch: return ingest(*s, d);
      case proto::MessageType::heartbeat: {
        proto::Heartbeat hb;
        if (const auto e = proto::decode_heartbeat(d.payload, hb); e != proto::DecodeError::ok) return reject(e);
        if (ClientEntry* c = client_of(*s, d.header.sender)) heard(*s, *c, d.header.sequence);
        return;
      }
      default:
        unexpected_.fetch_add(1, std::memory_order_relaxed);  // servers do not take snapshots
        return;
    }
  }

  void ingest(Session& s, const proto::DatagramView& d) {
    proto::ExperienceBatchView batch;
    if (const auto e = batch.decode(d.payload); e != proto::DecodeError::ok) return reject(e);
    if (batch.state_size() != s.state_size || batch.action_size() != s.action_size) {
      return reject(proto::DecodeError::wrong_shape);
    }
    ClientEntry* c = client_of(s, d.header.sender);
    if (c == nullptr) return reject(proto::DecodeError::unknown_session);
    heard(s, *c, d.header.sequence);
    s.datagrams.fetch_add(1, std::memory_order_relaxed);
    ExperienceRecord& r = record_for(s);
    for (std::size_t i = 0; i < batch.count(); ++i) {
      std::uint8_t flags = 0;
      batch.read(i, r.state.data(), r.action.data(), r.next_state.data(), r.reward, flags);
      r.terminal = (flags & proto::kTerminal) != 0;
      r.invalid = (flags & proto::kInvalid) != 0;
      r.irrelevant = (flags & proto::kIrrelevant) != 0;
      const ExperienceView e = r.view();
      // Checked again here (sizes, finiteness, limits; §6.7.1): nothing bad reaches a learner or a log.
      if (const Status st = check_experience(e, s.state_size, s.action_size, SanityLimits{}); st != Status::ok) {
        s.rejected[static_cast<std::size_t>(st)].fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      if (s.log) s.log->append(s.next_index, e);
      ++s.next_index;
      s.queue.push(e);
      ++c->experiences;
      s.accepted.fetch_add(1, std::memory_order_relaxed);
    }
    experiences_.fetch_add(batch.count(), std::memory_order_relaxed);
    wake_.notify_one();
  }

  ExperienceRecord& record_for(const Session& s) {
    auto& r = ingest_records_[{s.state_size, s.action_size}];
    if (!r) r = std::make_unique<ExperienceRecord>(s.state_size, s.action_size);
    return *r;
  }

  void warn_once(Session& s, const char* what) {
    if (warned_.insert(s.id).second) spdlog::warn("session {}: {}", s.id, what);
  }

  // ---- sending ------------------------------------------------------------
  std::vector<std::uint8_t>& hello_payload(Session& s) {
    proto::encode_hello(s.hello, payload_);
    return payload_;
  }

  void send_to(Session& s, proto::MessageType type, std::span<const std::uint8_t> payload,
               const udp::endpoint& to) {
    proto::encode_message(type, s.id, server_id_, sequence_++, payload, datagram_);
    boost::system::error_code ec;
    socket_.send_to(asio::buffer(datagram_), to, 0, ec);
    if (ec) {
      send_errors_.fetch_add(1, std::memory_order_relaxed);
    } else {
      sent_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  // PROTOCOL.md §4: to a client, a HEARTBEAT acknowledges how many of its
  // experiences the snapshot `snapshot_id` was trained on.
  void send_heartbeat(Session& s, const ClientEntry& c) {
    const proto::Heartbeat hb{static_cast<std::uint64_t>(now_ns()), c.acked, c.acked_snapshot};
    proto::encode_heartbeat(hb, payload_);
    send_to(s, proto::MessageType::heartbeat, payload_, c.endpoint);
  }

  // Send the session's newest weights to every live client (I/O thread).
  void publish(Session& s) {
    s.publish_due.store(false, std::memory_order_relaxed);
    Snapshot snap;
    bool complete = false;
    {
      std::lock_guard lock(s.mutex);
      const LearnerCounters& c = s.learner.counters();
      if (c.replays == s.replays_at_publish && c.divergence_resets == s.resets_at_publish) return;
      s.replays_at_publish = c.replays;
      s.resets_at_publish = c.divergence_resets;
      snap = s.learner.snapshot();
      // Everything received so far is stored (and, budgeted, thought about):
      // this snapshot can acknowledge every client's experiences.
      complete = s.queue.size() == 0 && (!options_.budgeted || c.replays >= s.budget);
    }
    // PROTOCOL.md §5: ids increase for as long as the data directory lives.
    s.last_snapshot_id = std::max(s.last_snapshot_id + 1, snap.replays);
    snap.snapshot_id = s.last_snapshot_id;
    s.snapshot_id.store(snap.snapshot_id, std::memory_order_relaxed);
    s.encoded = encode_snapshot(snap);
    const auto chunks = proto::split_snapshot(s.encoded, snap.snapshot_id, options_.chunk_bytes);
    const std::int64_t now = now_ns();
    for (ClientEntry& c : s.clients) {
      if (now - c.heard_ns > timeout_ns()) continue;
      for (const auto& chunk : chunks) {
        proto::encode_snapshot_chunk(chunk, payload_);
        send_to(s, proto::MessageType::snapshot_chunk, payload_, c.endpoint);
      }
      if (complete) {
        c.acked = c.experiences;
        c.acked_snapshot = snap.snapshot_id;
        send_heartbeat(s, c);
      }
    }
    s.published.fetch_add(1, std::memory_order_relaxed);
  }

  void on_publish_timer(const boost::system::error_code& ec) {
    if (ec) return;
    for (std::size_t i = 0; i < session_count_.load(); ++i) publish(*slots_[i]);
    publish_timer_.expires_after(options_.publish_interval);
    publish_timer_.async_wait([this](const boost::system::error_code& e) { on_publish_timer(e); });
  }

  void on_heartbeat_timer(const boost::system::error_code& ec) {
    if (ec) return;
    for (std::size_t i = 0; i < session_count_.load(); ++i) {
      Session& s = *slots_[i];
      const std::int64_t now = now_ns();
      for (const ClientEntry& c : s.clients) {
        if (now - c.heard_ns <= timeout_ns()) send_heartbeat(s, c);
      }
    }
    heartbeat_timer_.expires_after(options_.heartbeat_interval);
    heartbeat_timer_.async_wait([this](const boost::system::error_code& e) { on_heartbeat_timer(e); });
  }

  void on_persist_timer(const boost::system::error_code& ec) {
    if (ec) return;
    for (std::size_t i = 0; i < session_count_.load(); ++i) persist(*slots_[i]);
    persist_timer_.expires_after(options_.persist_interval);
    persist_timer_.async_wait([this](const boost::system::error_code& e) { on_persist_timer(e); });
  }

  // ---- thinking -------------------------------------------------------------
  void think_loop(int thread) {
    std::size_t start = static_cast<std::size_t>(thread);
    while (running_.load(std::memory_order_acquire)) {
      bool worked = false;
      const std::size_t n = session_count_.load(std::memory_order_acquire);
      for (std::size_t k = 0; k < n; ++k) {
        Session& s = *slots_[(start + k) % n];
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

  // One fair share of a session: store what arrived, then one batch of replays.
  bool think_once(Session& s) {
    bool worked = false;
    const bool budgeted = options_.budgeted;
    const auto thinks = static_cast<std::uint64_t>(s.learner.parameters().thinks);
    while (s.queue.pop(s.scratch)) {
      worked = true;
      // §7.6.2 on the server: the value of the greedy action in each state the
      // clients acted in; a sustained run above the threshold resets the weights.
      ActResult r;
      if (s.learner.greedy(s.scratch.state, s.greedy, &r) == Status::ok && s.monitor.observe(r.value)) {
        s.learner.reset_weights();
        s.resets.store(s.learner.counters().divergence_resets, std::memory_order_relaxed);
        spdlog::warn("session {}: divergence detected; weights reset (experiences kept)", s.id);
      }
      const Status st = s.learner.learn(s.scratch.view());
      if (st == Status::ok) {
        if (budgeted) s.budget += thinks;
      } else {
        s.rejected[static_cast<std::size_t>(st)].fetch_add(1, std::memory_order_relaxed);
      }
    }
    int batch = options_.think_batch;
    if (budgeted) {
      const std::uint64_t done = s.learner.counters().replays;
      batch = s.budget > done ? static_cast<int>(std::min<std::uint64_t>(s.budget - done, batch)) : 0;
    }
    if (batch > 0 && s.learner.think(batch) > 0) worked = true;
    const LearnerCounters& c = s.learner.counters();
    s.stored.store(c.experiences_stored, std::memory_order_relaxed);
    s.replays.store(c.replays, std::memory_order_relaxed);
    if (budgeted && worked && c.replays >= s.budget && !s.publish_due.exchange(true)) {
      // The budget is met: publish now rather than at the next interval.
      asio::post(io_, [this, &s] { publish(s); });
    }
    return worked;
  }

  // ---- HTTP -------------------------------------------------------------------
  int route(const std::string& target, std::string& type, std::string& body) {
    if (target == "/metrics") {
      type = "text/plain; version=0.0.4";
      body = metrics();
      return 200;
    }
    if (target == "/status") {
      type = "application/json";
      body = status();
      return 200;
    }
    type = "text/plain";
    body = "not found: try /metrics or /status\n";
    return 404;
  }

  ServerOptions options_;
  std::uint32_t server_id_ = 0;
  std::uint16_t port_ = 0;
  asio::io_context io_;
  udp::socket socket_;
  asio::steady_timer publish_timer_, heartbeat_timer_, persist_timer_;
  std::thread io_thread_;
  std::vector<std::thread> thinkers_;
  int think_threads_ = 1;
  std::atomic<bool> running_{false};
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  std::unique_ptr<HttpServer> http_;

  std::vector<std::unique_ptr<Session>> slots_;   // fixed size; filled in order, never removed
  std::atomic<std::size_t> session_count_{0};
  std::unordered_map<std::uint32_t, Session*> index_;  // I/O thread
  std::set<std::uint32_t> warned_;                     // I/O thread
  std::map<std::pair<int, int>, std::unique_ptr<ExperienceRecord>> ingest_records_;  // I/O thread

  std::array<std::uint8_t, 65536> buffer_{};
  udp::endpoint from_;
  std::vector<std::uint8_t> payload_, datagram_;
  std::uint64_t sequence_ = 0;
  std::atomic<std::uint64_t> received_{0}, experiences_{0}, sent_{0}, send_errors_{0}, unexpected_{0},
      sessions_refused_{0};
  std::array<std::atomic<std::uint64_t>, proto::decode_error_count> rejected_{};
  const std::int64_t started_ns_ = now_ns();
};

std::string Server::Impl::metrics() const {
  std::ostringstream m;
  auto family = [&m](const char* name, const char* type, const char* help) {
    m << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
  };
  family("wirefit_datagrams_received_total", "counter", "UDP datagrams received");
  m << "wirefit_datagrams_received_total " << received_.load() << '\n';
  family("wirefit_datagrams_rejected_total", "counter", "datagrams dropped, by reason (PROTOCOL.md)");
  for (int i = 1; i < proto::decode_error_count; ++i) {
    m << "wirefit_datagrams_rejected_total{reason=\"" << proto::to_string(static_cast<proto::DecodeError>(i))
      << "\"} " << rejected_[static_cast<std::size_t>(i)].load() << '\n';
  }
  family("wirefit_datagrams_sent_total", "counter", "datagrams sent");
  m << "wirefit_datagrams_sent_total " << sent_.load() << '\n';
  family("wirefit_send_errors_total", "counter", "datagrams the socket refused");
  m << "wirefit_send_errors_total " << send_errors_.load() << '\n';
  family("wirefit_sessions_refused_total", "counter", "sessions not created (limit reached)");
  m << "wirefit_sessions_refused_total " << sessions_refused_.load() << '\n';
  family("wirefit_sessions", "gauge", "sessions");
  const std::size_t n = session_count_.load(std::memory_order_acquire);
  m << "wirefit_sessions " << n << '\n';
  struct PerSession {
    const char* name;
    const char* type;
    const char* help;
    std::atomic<std::uint64_t> Session::*field;
  };
  static const PerSession per_session[] = {
      {"wirefit_session_experiences_total", "counter", "experiences accepted", &Session::accepted},
      {"wirefit_session_stored_total", "counter", "experiences stored in the replay buffer", &Session::stored},
      {"wirefit_session_thinks_total", "counter", "experience replays", &Session::replays},
      {"wirefit_session_snapshots_total", "counter", "snapshots published", &Session::published},
      {"wirefit_session_divergence_resets_total", "counter", "weight resets after divergence", &Session::resets},
      {"wirefit_session_datagrams_total", "counter", "experience datagrams accepted", &Session::datagrams},
      {"wirefit_session_datagrams_lost_total", "counter", "datagrams missing from the sequence", &Session::lost},
      {"wirefit_session_clients", "gauge", "clients known", &Session::client_count},
      {"wirefit_session_persisted_experiences", "gauge", "experiences on disk", &Session::persisted},
  };
  for (const auto& f : per_session) {
    family(f.name, f.type, f.help);
    for (std::size_t i = 0; i < n; ++i) {
      const Session& s = *slots_[i];
      m << f.name << "{session=\"" << s.id << "\"} " << (s.*f.field).load() << '\n';
    }
  }
  family("wirefit_session_queue_dropped_total", "counter", "experiences dropped from a full queue");
  for (std::size_t i = 0; i < n; ++i) {
    m << "wirefit_session_queue_dropped_total{session=\"" << slots_[i]->id << "\"} " << slots_[i]->queue.dropped() << '\n';
  }
  family("wirefit_session_experiences_rejected_total", "counter", "experiences refused, by reason");
  for (std::size_t i = 0; i < n; ++i) {
    for (int r = 1; r < status_count; ++r) {
      const auto v = slots_[i]->rejected[static_cast<std::size_t>(r)].load();
      if (v > 0) {
        m << "wirefit_session_experiences_rejected_total{session=\"" << slots_[i]->id << "\",reason=\""
          << to_string(static_cast<Status>(r)) << "\"} " << v << '\n';
      }
    }
  }
  return m.str();
}

std::string Server::Impl::status() const {
  nlohmann::json sessions = nlohmann::json::array();
  const std::size_t n = session_count_.load(std::memory_order_acquire);
  std::uint64_t thinks = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Session& s = *slots_[i];
    thinks += s.replays.load();
    nlohmann::json rejected = nlohmann::json::object();
    for (int r = 1; r < status_count; ++r) {
      if (const auto v = s.rejected[static_cast<std::size_t>(r)].load()) rejected[std::string(to_string(static_cast<Status>(r)))] = v;
    }
    sessions.push_back({{"session", s.id}, {"state_size", s.state_size}, {"action_size", s.action_size},
                        {"hidden", s.hello.parameters.hidden}, {"wires", s.hello.parameters.wires},
                        {"parameter_digest", s.hello.parameter_digest},
                        {"clients", s.client_count.load()}, {"experiences", s.accepted.load()},
                        {"stored", s.stored.load()}, {"thinks", s.replays.load()},
                        {"snapshot_id", s.snapshot_id.load()}, {"snapshots", s.published.load()},
                        {"divergence_resets", s.resets.load()}, {"queue_dropped", s.queue.dropped()},
                        {"datagrams", s.datagrams.load()}, {"datagrams_lost", s.lost.load()},
                        {"rejected", rejected}, {"persisted", s.persisted.load()},
                        {"restored_experiences", s.restored.load()},
                        {"restored_snapshot_id", s.restored_snapshot.load()},
                        {"persisted_snapshot_id", s.persisted_snapshot.load()},
                        {"torn_bytes", s.torn_bytes.load()}});
  }
  nlohmann::json rejected = nlohmann::json::object();
  for (int i = 1; i < proto::decode_error_count; ++i) {
    rejected[std::string(proto::to_string(static_cast<proto::DecodeError>(i)))] = rejected_[static_cast<std::size_t>(i)].load();
  }
  const nlohmann::json j = {
      {"server_id", server_id_},
      {"uptime_seconds", static_cast<double>(now_ns() - started_ns_) * 1e-9},
      {"udp_port", udp_port()},
      {"think_threads", think_threads_},
      {"budgeted", options_.budgeted},
      {"data_dir", options_.data_dir},
      {"datagrams_received", received_.load()},
      {"datagrams_rejected", rejected},
      {"experiences_received", experiences_.load()},
      {"thinks", thinks},
      {"sessions", sessions}};
  return j.dump();
}

Server::Server(const ServerOptions& options) : impl_(std::make_unique<Impl>(options)) {}
Server::~Server() = default;
void Server::start() { impl_->start(); }
void Server::stop() { impl_->stop(); }
std::uint16_t Server::udp_port() const noexcept { return impl_->udp_port(); }
std::uint16_t Server::http_port() const noexcept { return impl_->http_port(); }
std::string Server::metrics() const { return impl_->metrics(); }
std::string Server::status() const { return impl_->status(); }

}  // namespace wirefit::server
