// A Client in process (§5.3, act-learn-think-MT): a ThreadedLearner acts on the robot's thread
// and thinks on its own.

#include <stdexcept>

#include "backend.hpp"
#include "wirefit/common/clock.hpp"
#include "wirefit/common/threaded_learner.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit {

/// Read and check a starting snapshot; throws std::runtime_error naming the problem.
Snapshot load_initial(const ClientOptions& o) {
  Snapshot s;
  if (const SnapshotError e = load_snapshot(o.initial_snapshot, s); e != SnapshotError::ok) {
    throw std::runtime_error("cannot use snapshot '" + o.initial_snapshot +
                             "': " + std::string(to_string(e)));
  }
  return s;
}

namespace {

class LocalBackend final : public Client::Backend {
 public:
  explicit LocalBackend(const ClientOptions& o)
      : learner_(o.state_size, o.action_size, o.parameters, o.local) {
    if (const std::string problem = learner_.actor().set_limits(o.state_limits); !problem.empty()) {
      throw std::invalid_argument(problem);
    }
    if (!o.initial_snapshot.empty()) {
      if (const SnapshotError e = learner_.restore(load_initial(o)); e != SnapshotError::ok) {
        throw std::runtime_error("cannot use snapshot '" + o.initial_snapshot +
                                 "': " + std::string(to_string(e)));
      }
    }
    learner_.start();
  }
  ~LocalBackend() override { learner_.stop(); }

  Status act(std::span<const double> state, std::span<double> action,
             ActResult* result) noexcept override {
    return learner_.act(state, action, result);
  }
  Status greedy(std::span<const double> state, std::span<double> action,
                ActResult* result) noexcept override {
    return learner_.greedy(state, action, result);
  }
  Status learn(const ExperienceView& e) noexcept override { return learner_.learn(e); }
  Status learn_all(std::span<const ExperienceView> experiences) noexcept override {
    return learner_.learn_all(experiences);  // queued together: the same run gives the same numbers
  }
  Status check(const ExperienceView& e) const noexcept override {
    return check_experience(e, learner_.state_size(), learner_.action_size(), learner_.actor().limits());
  }
  bool wait_for_weights(std::chrono::milliseconds) override { return learner_.wait_until_thought(); }
  Snapshot snapshot() const override { return learner_.snapshot(); }
  void fill(ClientStats& s) const noexcept override {
    const ThreadedCounters c = learner_.counters();
    s.acts = c.acts;
    s.learned = c.learned;
    s.rejected = c.rejected;
    for_each_learner_counter([](const CounterInfo&, auto& to, const auto& from) { to = from; }, s, c);
    s.snapshots_applied = c.swapped_in;
    // As a remote client reports them: the id (here, the count) of the weights published to the act
    // side, and how long ago that was (or since the client started).
    s.snapshot_id = c.published;
    s.weights_age_seconds = seconds_since(c.published_at_ns > 0 ? c.published_at_ns : start_ns_);
  }
  bool set_replay_transform(const ReplayTransform* transform) override {
    learner_.set_replay_transform(transform);
    return true;
  }
  bool remote() const noexcept override { return false; }

 private:
  mutable ThreadedLearner learner_;
  const std::int64_t start_ns_ = steady_ns();
};

}  // namespace

std::unique_ptr<Client::Backend> make_local_backend(const ClientOptions& o) { return std::make_unique<LocalBackend>(o); }

}  // namespace wirefit
