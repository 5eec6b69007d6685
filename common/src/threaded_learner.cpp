#include "wirefit/common/threaded_learner.hpp"

#include "wirefit/common/clock.hpp"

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
      options_(options),
      engine_(state_size, action_size, parameters, options, options.queue_capacity),
      rate_(options.max_replays_per_second),
      mailbox_(engine_.learner().network()),
      actor_(state_size, action_size, parameters, split_actor_seed(parameters)) {}

ThreadedLearner::~ThreadedLearner() { stop(); }

void ThreadedLearner::start() {
  // §5.2: think runs at lower priority so act can begin as soon as data arrives.
  workers_.start(1, [this](int) { think_loop(); }, options_.priority);
}

void ThreadedLearner::stop() {
  workers_.stop([this] {
    std::lock_guard lock(wake_mutex_);
    wake_.notify_all();
  });
}

Status ThreadedLearner::act(std::span<const double> state, std::span<double> action,
                            ActResult* result) noexcept {
  const Network& network = mailbox_.acquire();
  const Status s = actor_.act(network, state, action, result);
  if (s == Status::ok) acts_.fetch_add(1, std::memory_order_relaxed);
  return s;
}

Status ThreadedLearner::greedy(std::span<const double> state, std::span<double> action,
                               ActResult* result) noexcept {
  return actor_.greedy(mailbox_.acquire(), state, action, result);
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
  engine_.submit_all(experiences);
  learned_.fetch_add(experiences.size(), std::memory_order_relaxed);
  return Status::ok;
}

void ThreadedLearner::publish_locked() noexcept {
  mailbox_.publish(engine_.learner().network());
  engine_.published();
  published_at_ns_.store(steady_ns(), std::memory_order_relaxed);
}

void ThreadedLearner::think_loop() {
  while (workers_.running()) {
    bool worked = false;
    {
      std::lock_guard lock(learner_mutex_);
      const ThinkEngine::Round round = engine_.step(rate_, ReplayRate::Clock::now());
      if (round.publish_due) publish_locked();
      worked = round.worked;
    }
    if (!worked) {
      std::unique_lock lock(wake_mutex_);
      wake_.wait_for(lock, kIdlePoll);
    }
  }
}

bool ThreadedLearner::wait_until_thought() {
  if (!workers_.running()) return false;
  if (!options_.budgeted()) return true;
  // The engine's work depends only on what was submitted and on the budget,
  // so doing it here gives the same weights as the think thread would.
  std::lock_guard lock(learner_mutex_);
  if (engine_.run_until_idle()) publish_locked();
  return true;
}

Snapshot ThreadedLearner::snapshot() {
  std::lock_guard lock(learner_mutex_);
  return engine_.learner().snapshot();
}

SnapshotError ThreadedLearner::restore(const Snapshot& snapshot) {
  std::lock_guard lock(learner_mutex_);
  const SnapshotError e = engine_.restore(snapshot);
  if (e == SnapshotError::ok) publish_locked();
  return e;
}

Status ThreadedLearner::preload(const ExperienceView& experience) {
  std::lock_guard lock(learner_mutex_);
  return engine_.preload(experience);
}

void ThreadedLearner::set_replay_transform(const ReplayTransform* transform) {
  std::lock_guard lock(learner_mutex_);
  engine_.learner().set_replay_transform(transform);
}

ThreadedCounters ThreadedLearner::counters() const noexcept {
  ThreadedCounters c;
  static_cast<ThinkCounters&>(c) = engine_.counters();
  c.acts = acts_.load(std::memory_order_relaxed);
  c.learned = learned_.load(std::memory_order_relaxed);
  for (std::size_t i = 0; i < c.rejected.size(); ++i) {
    c.rejected[i] = rejected_[i].load(std::memory_order_relaxed);
  }
  c.published = mailbox_.published();
  c.swapped_in = mailbox_.taken();
  c.published_at_ns = published_at_ns_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace wirefit
