#pragma once
// A think server's session (private to server/src): its think engine, its
// ingest side and its counters, shared by the parts of the core: the session
// registry that makes and finds sessions, the store (experience logs,
// snapshots, restore), the think scheduler (think threads, publishing), the
// metrics table (/metrics, /status) and Core itself (feeding sessions).

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "wirefit/common/parameter_json.hpp"
#include "wirefit/common/think_engine.hpp"
#include "wirefit/common/sanity.hpp"
#include "wirefit/server/disk.hpp"
#include "wirefit/server/experience_log.hpp"
#include "wirefit/proto/snapshot.hpp"

#include "wirefit/proto/datagram.hpp"
#include "wirefit/server/options.hpp"

namespace wirefit::server {

/// The think engine of a session: what an in-process learner runs, with the
/// server's thinking options.
inline ThinkOptions session_think_options(const ServerOptions& o, const proto::Hello& h) {
  ThinkOptions t;
  t.think_batch = o.think_batch;
  t.max_replays_per_second = o.budgeted ? 0.0 : o.think_rate;
  t.thinks_per_experience = o.budgeted ? h.parameters.thinks : o.think_cap;  // a sentinel is resolved by the engine
  t.replay_growth = ReplayGrowth::lazy;  // memory follows what is stored, not what a HELLO asks for
  t.score_fresh = o.quality == ServerOptions::Quality::fresh;  // the quality figure (PROTOCOL.md §4)
  return t;
}

// One experience as the replay buffer and the queue hold it.
inline std::size_t record_bytes(const proto::Hello& h) noexcept {
  return ReplayBuffer::bytes_at_capacity(static_cast<int>(h.state_size), static_cast<int>(h.action_size), 1);
}

// Repeated refusals are logged at the 1st, 2nd, 4th, 8th, ... so that a flood of bad HELLOs
// cannot flood the log; `n` counts from 1.
inline bool worth_logging(std::uint64_t n) noexcept { return (n & (n - 1)) == 0; }

/// A population's servers may train one session from different seeds
/// (ServerOptions::seed_offset): the weights' initialisation and the replay
/// sampling differ, the session's HELLO does not.
inline LearnerParameters with_seed_offset(LearnerParameters p, std::uint64_t offset) {
  p.seed += offset;
  return p;
}

/// One learning session: a think engine (learner, replay buffer, queue,
/// divergence watch), fed by any number of clients.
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
        snapshot_bytes(o.snapshot_rate_in_use()),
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
  const std::size_t reserved;  // bytes held against ServerOptions::memory (SessionRegistry::reservation)

  // Think side: guarded by `mutex` (the engine's producer side by `io_mutex`).
  std::mutex mutex;
  /// Threads waiting for `mutex` in lock_session: think threads, which take it with try_lock round
  /// after round, leave the session alone meanwhile, so that no waiter starves (std::mutex is not fair).
  std::atomic<int> waiting{0};
  ThinkEngine engine;
  ReplayRate rate{engine.options().max_replays_per_second};  // think threads only, with the session locked
  /// ServerOptions::snapshot_rate, in bytes (the same bucket as `rate`, with debt); the publishing
  /// thread's only (ThinkScheduler::publish runs on the listener's I/O thread).
  ReplayRate snapshot_bytes;
  std::atomic<std::uint64_t> snapshots_deferred{0};  // publishes put off by snapshot_bytes
  std::uint64_t replays_at_publish = ~0ULL;
  std::uint64_t stored_at_publish = ~0ULL;  // while an online scaling watches, only the stored count moves
  std::uint64_t resets_at_publish = 0;
  /// The quality figure of the weights last published (ServerOptions::quality: ThinkEngine::fresh_error,
  /// or Learner::recent_error over the newest kQualitySlice experiences; NaN until known): written at
  /// publish, read by any thread.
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
        gaps += ahead.begin()->first > at ? ahead.begin()->first - at : 0;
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

// `s.mutex` for anyone but a think thread (publishing, persisting): see Session::waiting.
inline std::unique_lock<std::mutex> lock_session(Session& s) {
  s.waiting.fetch_add(1, std::memory_order_relaxed);
  std::unique_lock lock(s.mutex);
  s.waiting.fetch_sub(1, std::memory_order_relaxed);
  return lock;
}

}  // namespace wirefit::server
