#include "wirefit/common/threaded_learner.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>

namespace wirefit {
namespace {

constexpr auto kIdlePoll = std::chrono::microseconds(200);

}  // namespace

ThreadedLearner::ThreadedLearner(int state_size, int action_size,
                                 const LearnerParameters& parameters,
                                 const ThreadedOptions& options)
    : state_size_(state_size),
      action_size_(action_size),
      parameters_(parameters),
      options_([&options] {
        ThreadedOptions o = options;
        o.publish_every = std::max(1, o.publish_every);
        return o;
      }()),
      learner_(std::make_unique<Learner>(state_size, action_size, parameters)),
      mailbox_(learner_->network()),
      actor_(state_size, action_size, parameters, split_actor_seed(parameters)),
      queue_(state_size, action_size, options.queue_capacity),
      scratch_(state_size, action_size) {}

ThreadedLearner::~ThreadedLearner() { stop(); }

void ThreadedLearner::start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] { think_loop(); });
  if (options_.low_priority) {
    // §5.2: think runs at lower priority so act can begin as soon as data arrives.
    sched_param param{};
    param.sched_priority = 0;
    pthread_setschedparam(thread_.native_handle(), SCHED_IDLE, &param);
  }
}

void ThreadedLearner::stop() {
  if (!running_.exchange(false)) return;
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  thought_.notify_all();
}

Status ThreadedLearner::act(std::span<const double> state, std::span<double> action,
                            ActResult* result) noexcept {
  const Network& network = mailbox_.acquire();
  ActResult local;
  const Status s = actor_.act(network, state, action, &local);
  if (s != Status::ok) return s;
  acts_.fetch_add(1, std::memory_order_relaxed);
  if (local.diverged) reset_requested_.store(true, std::memory_order_release);
  if (result != nullptr) *result = local;
  return Status::ok;
}

Status ThreadedLearner::learn(const ExperienceView& experience) noexcept {
  return learn_all(std::span<const ExperienceView>(&experience, 1));
}

Status ThreadedLearner::learn_all(std::span<const ExperienceView> experiences) noexcept {
  for (const ExperienceView& e : experiences) {
    const Status s = check_experience(e, state_size_, action_size_, actor_.limits());
    if (s != Status::ok) {
      rejected_[static_cast<std::size_t>(s)].fetch_add(1, std::memory_order_relaxed);
      return s;
    }
  }
  queue_.push_all(experiences);
  learned_.fetch_add(experiences.size(), std::memory_order_relaxed);
  return Status::ok;
}

void ThreadedLearner::submit(const ExperienceView& experience) noexcept { queue_.push(experience); }

void ThreadedLearner::drain_queue() {
  while (queue_.pop(scratch_)) {
    // Already checked on the act side; the learner checks again against its own limits.
    if (learner_->learn(scratch_.view()) == Status::ok) {
      stored_.fetch_add(1, std::memory_order_relaxed);
      if (options_.budgeted()) {
        budget_.fetch_add(static_cast<std::uint64_t>(options_.thinks_per_experience),
                          std::memory_order_relaxed);
      }
    }
  }
  overwritten_.store(learner_->replay().overwritten(), std::memory_order_relaxed);
}

void ThreadedLearner::think_loop() {
  std::uint64_t& since_publish = unpublished_replays_;
  while (running_.load(std::memory_order_acquire)) {
    bool worked = false;
    {
      std::lock_guard lock(learner_mutex_);
      drain_queue();
      if (reset_requested_.exchange(false, std::memory_order_acq_rel)) {
        learner_->reset_weights();  // §7.6.2: fresh weights, keep the experiences
        resets_.fetch_add(1, std::memory_order_relaxed);
        since_publish = options_.publish_every;  // publish the reset at once
      }
      int batch = options_.think_batch;
      if (options_.budgeted()) {
        const std::uint64_t budget = budget_.load(std::memory_order_relaxed);
        const std::uint64_t done = replays_.load(std::memory_order_relaxed);
        batch = budget > done ? static_cast<int>(std::min<std::uint64_t>(budget - done, batch)) : 0;
      }
      const int replayed = learner_->think(batch);
      if (replayed > 0) {
        replays_.fetch_add(static_cast<std::uint64_t>(replayed), std::memory_order_relaxed);
        since_publish += static_cast<std::uint64_t>(replayed);
        worked = true;
      }
      const bool budget_reached =
          options_.budgeted() &&
          replays_.load(std::memory_order_relaxed) >= budget_.load(std::memory_order_relaxed);
      if (since_publish >= static_cast<std::uint64_t>(options_.publish_every) ||
          (budget_reached && since_publish > 0)) {
        mailbox_.publish(learner_->network().parameters());
        published_.fetch_add(1, std::memory_order_release);
        since_publish = 0;
      }
      unpublished_.store(since_publish, std::memory_order_release);
    }
    { std::lock_guard wake(wake_mutex_); }  // a waiter is either waiting or will see the new state
    thought_.notify_all();
    if (!worked) {
      std::unique_lock lock(wake_mutex_);
      wake_.wait_for(lock, kIdlePoll);
    }
  }
}

bool ThreadedLearner::wait_until_thought() {
  if (!options_.budgeted()) return running_.load();
  std::unique_lock lock(wake_mutex_);
  wake_.notify_all();
  return thought_.wait_for(lock, std::chrono::seconds(60), [this] {
    if (!running_.load()) return true;
    std::lock_guard inner(learner_mutex_);
    return queue_.size() == 0 && replays_.load() >= budget_.load() &&
           unpublished_.load() == 0;
  }) && running_.load();
}

Snapshot ThreadedLearner::snapshot() {
  std::lock_guard lock(learner_mutex_);
  return learner_->snapshot();
}

SnapshotError ThreadedLearner::restore(const Snapshot& snapshot) {
  std::lock_guard lock(learner_mutex_);
  const SnapshotError e = learner_->restore(snapshot);
  if (e == SnapshotError::ok) {
    mailbox_.publish(learner_->network().parameters());
    published_.fetch_add(1, std::memory_order_release);
  }
  return e;
}

Status ThreadedLearner::preload(const ExperienceView& experience) {
  std::lock_guard lock(learner_mutex_);
  const Status s = learner_->learn(experience);
  if (s == Status::ok) stored_.fetch_add(1, std::memory_order_relaxed);
  overwritten_.store(learner_->replay().overwritten(), std::memory_order_relaxed);
  return s;
}

void ThreadedLearner::set_replay_transform(const ReplayTransform* transform) {
  std::lock_guard lock(learner_mutex_);
  learner_->set_replay_transform(transform);
}

ThreadedCounters ThreadedLearner::counters() const noexcept {
  ThreadedCounters c;
  c.acts = acts_.load(std::memory_order_relaxed);
  c.learned = learned_.load(std::memory_order_relaxed);
  for (std::size_t i = 0; i < c.rejected.size(); ++i) {
    c.rejected[i] = rejected_[i].load(std::memory_order_relaxed);
  }
  c.queue_dropped = queue_.dropped();
  c.stored = stored_.load(std::memory_order_relaxed);
  c.replay_overwritten = overwritten_.load(std::memory_order_relaxed);
  c.replays = replays_.load(std::memory_order_relaxed);
  c.published = mailbox_.published();
  c.swapped_in = mailbox_.taken();
  c.divergence_resets = resets_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace wirefit
