// A Client whose thinking is on servers (§5.3, act-learn-think-C/S): it acts here on the newest
// weights its transport brought, and queues its experiences for the transport to send.

#include <algorithm>
#include <array>
#include <condition_variable>
#include <mutex>
#include <stdexcept>

#include "backend.hpp"
#include "transport.hpp"
#include "wirefit/common/actor.hpp"
#include "wirefit/common/clock.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/common/replay_transform.hpp"
#include "wirefit/common/threaded_learner.hpp"
#include "wirefit/common/weight_mailbox.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit {
namespace {

/// The initial weights: exactly those a Learner with these parameters starts from.
Snapshot initial_weights(const ClientOptions& o) {
  return Learner(o.state_size, o.action_size, without_replay(o.parameters)).snapshot();
}

class RemoteBackend final : public Client::Backend, public TransportHost {
 public:
  RemoteBackend(const ClientOptions& o, std::uint32_t client_id)
      : state_size_(o.state_size),
        action_size_(o.action_size),
        applied_(o.initial_snapshot.empty() ? initial_weights(o) : load_initial(o)),
        mailbox_(make_network(o)),
        actor_(o.state_size, o.action_size, o.parameters,
               split_actor_seed(o.parameters)),
        queue_(o.state_size, o.action_size, std::max<std::size_t>(1, o.queue_capacity)),
        start_ns_(steady_ns()) {
    if (const std::string problem = actor_.set_limits(o.state_limits); !problem.empty()) {
      throw std::invalid_argument(problem);
    }
    if (!same_shape(applied_, o.state_size, o.action_size, o.parameters)) {
      throw std::runtime_error("snapshot '" + o.initial_snapshot + "' is not of this client's shape");
    }
    assign_weights(applied_, mailbox_.back());
    mailbox_.publish();
    applied_id_.store(applied_.snapshot_id);
    hello_.state_size = static_cast<std::uint32_t>(o.state_size);
    hello_.action_size = static_cast<std::uint32_t>(o.action_size);
    hello_.role = 0;
    hello_.parameters = with_state_vectors(o.parameters, o.state_size);
    hello_.parameter_digest = proto::parameter_digest(hello_.parameters);
    transport_ = make_transport(o, client_id);
    transport_->start(*this);
  }
  ~RemoteBackend() override { transport_->stop(); }

  Status act(std::span<const double> state, std::span<double> action,
             ActResult* result) noexcept override {
    const Status s = actor_.act(current_network(), state, action, result);
    if (s == Status::ok) acts_.fetch_add(1, std::memory_order_relaxed);
    return s;
  }

  Status greedy(std::span<const double> state, std::span<double> action,
                ActResult* result) noexcept override {
    return actor_.greedy(current_network(), state, action, result);
  }

  Status learn(const ExperienceView& e) noexcept override {
    const Status s = check_experience(e, state_size_, action_size_, actor_.limits());
    if (s != Status::ok) {
      rejected_[static_cast<std::size_t>(s)].fetch_add(1, std::memory_order_relaxed);
      return s;
    }
    queue_.push(e);
    learned_.fetch_add(1, std::memory_order_relaxed);
    return Status::ok;
  }

  /// Checked together and queued together, so that they travel in one
  /// datagram and the server stores them before it thinks about either
  /// (a vetoed step's two experiences, §5.4): the same run gives the same
  /// numbers as in process.
  Status learn_all(std::span<const ExperienceView> experiences) noexcept override {
    for (const ExperienceView& e : experiences) {
      if (const Status s = check(e); s != Status::ok) return learn(e);  // refused and counted
    }
    queue_.push_all(experiences);
    learned_.fetch_add(experiences.size(), std::memory_order_relaxed);
    return Status::ok;
  }

  Status check(const ExperienceView& e) const noexcept override {
    return check_experience(e, state_size_, action_size_, actor_.limits());
  }

  bool wait_for_weights(std::chrono::milliseconds timeout) override {
    transport_->flush();
    // In the client's numbering (PROTOCOL.md §4): a lost datagram does not hold the acknowledgement
    // back (its numbers are passed and resent), so a timeout says nothing about the next call.
    const std::uint64_t wanted = learned_.load() - queue_.dropped();
    std::unique_lock lock(mutex_);
    // Done when the server has acknowledged every experience this client
    // sent in a snapshot that thought about all of them, and it is applied.
    const bool done = applied_cv_.wait_for(lock, timeout, [&] {
      return acked_experiences_ >= wanted && applied_.snapshot_id >= acked_snapshot_;
    });
    if (!done) timeouts_.fetch_add(1, std::memory_order_relaxed);
    return done;
  }

  Snapshot snapshot() const override {
    std::lock_guard lock(mutex_);
    return applied_;
  }

  void fill(ClientStats& s) const noexcept override {
    s.remote = true;
    s.acts = acts_.load(std::memory_order_relaxed);
    s.learned = learned_.load(std::memory_order_relaxed);
    for (std::size_t i = 0; i < s.rejected.size(); ++i) s.rejected[i] = rejected_[i].load();
    s.queue_dropped = queue_.dropped();
    s.snapshots_applied = applied_count_.load(std::memory_order_relaxed);
    s.snapshots_refused = refused_.load(std::memory_order_relaxed);
    s.weight_wait_timeouts = timeouts_.load(std::memory_order_relaxed);
    s.snapshot_id = applied_id_.load(std::memory_order_relaxed);
    s.stored = applied_stored_.load(std::memory_order_relaxed);
    s.replays = applied_replays_.load(std::memory_order_relaxed);
    s.divergence_resets = applied_resets_.load(std::memory_order_relaxed);
    const std::int64_t since = taken_at_ns_.load(std::memory_order_relaxed);
    s.weights_age_seconds = seconds_since(since > 0 ? since : start_ns_);
    transport_->fill(s);
  }

  bool set_replay_transform(const ReplayTransform*) override { return false; }
  bool remote() const noexcept override { return true; }

  // ---- TransportHost (I/O thread) ----------------------------------------
  const proto::Hello& hello() const noexcept override { return hello_; }
  bool next_experience(ExperienceRecord& out) noexcept override { return queue_.pop(out); }
  std::uint64_t applied_id() const noexcept override { return applied_id_.load(); }
  void acknowledged(std::uint64_t experiences, std::uint64_t snapshot_id) override {
    {
      std::lock_guard lock(mutex_);
      acked_experiences_ = experiences;
      acked_snapshot_ = snapshot_id;
    }
    applied_cv_.notify_all();
  }

  SnapshotError offer_snapshot(std::span<const std::uint8_t> bytes) override {
    SnapshotError e = decode_snapshot(bytes, incoming_);
    if (e == SnapshotError::ok &&
        (!same_shape(incoming_, state_size_, action_size_, hello_.parameters) ||
         !assign_weights(incoming_, mailbox_.back()))) {
      e = SnapshotError::wrong_shape;
    }
    if (e != SnapshotError::ok) {
      refused_.fetch_add(1, std::memory_order_relaxed);
      return e;
    }
    mailbox_.publish();  // wait-free handoff to act of the weights assigned above
    published_at_ns_.store(steady_ns(),
                           std::memory_order_release);
    {
      std::lock_guard lock(mutex_);
      std::swap(applied_, incoming_);
    }
    applied_id_.store(applied_.snapshot_id);
    applied_stored_.store(applied_.experiences, std::memory_order_relaxed);
    applied_replays_.store(applied_.replays, std::memory_order_relaxed);
    applied_resets_.store(applied_.divergence_resets, std::memory_order_relaxed);
    applied_count_.fetch_add(1, std::memory_order_relaxed);
    applied_cv_.notify_all();
    return SnapshotError::ok;
  }

 private:
  /// The newest applied weights (act thread), noting when they were taken.
  const Network& current_network() noexcept {
    bool swapped = false;
    const Network& network = mailbox_.acquire(&swapped);
    if (swapped) {
      taken_at_ns_.store(published_at_ns_.load(std::memory_order_acquire), std::memory_order_relaxed);
    }
    return network;
  }

  static Network make_network(const ClientOptions& o) {
    return Network(learner_shape(o.state_size, o.action_size, o.parameters), o.parameters.fast_tanh);
  }

  int state_size_;
  int action_size_;
  mutable std::mutex mutex_;       // guards applied_ (never taken by act)
  std::condition_variable applied_cv_;
  Snapshot applied_;
  Snapshot incoming_;              // I/O-thread-owned
  WeightMailbox mailbox_;
  Actor actor_;                    // act-thread-owned
  ExperienceQueue queue_;
  proto::Hello hello_;
  std::unique_ptr<Transport> transport_;
  std::int64_t start_ns_;
  std::uint64_t acked_experiences_ = 0, acked_snapshot_ = 0;  // guarded by mutex_
  std::atomic<std::int64_t> published_at_ns_{0};
  std::atomic<std::int64_t> taken_at_ns_{0};
  std::atomic<std::uint64_t> applied_id_{0};
  std::atomic<std::uint64_t> applied_count_{0};
  std::atomic<std::uint64_t> applied_stored_{0}, applied_replays_{0}, applied_resets_{0};
  std::atomic<std::uint64_t> refused_{0};
  std::atomic<std::uint64_t> timeouts_{0};
  std::atomic<std::uint64_t> acts_{0};
  std::atomic<std::uint64_t> learned_{0};
  std::array<std::atomic<std::uint64_t>, status_count> rejected_{};
};

}  // namespace

std::unique_ptr<Client::Backend> make_remote_backend(const ClientOptions& o, std::uint32_t client_id) {
  return std::make_unique<RemoteBackend>(o, client_id);
}

}  // namespace wirefit
