#include "wirefit/common/think_engine.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cmath>

namespace wirefit {

std::string_view think_priority_name(ThinkPriority priority) noexcept {
  return priority == ThinkPriority::idle ? "idle" : "normal";
}

bool parse_think_priority(std::string_view text, ThinkPriority& out) noexcept {
  if (text == "idle") {
    out = ThinkPriority::idle;
  } else if (text == "normal") {
    out = ThinkPriority::normal;
  } else {
    return false;
  }
  return true;
}

bool set_think_priority(std::thread& thread, ThinkPriority priority) noexcept {
  sched_param param{};
  param.sched_priority = 0;
  return pthread_setschedparam(thread.native_handle(),
                               priority == ThinkPriority::idle ? SCHED_IDLE : SCHED_OTHER, &param) == 0;
}

ThinkEngine::ThinkEngine(int state_size, int action_size, const LearnerParameters& parameters,
                         const ThinkOptions& options, std::size_t queue_capacity)
    : options_([&options, &parameters] {
        ThinkOptions o = options;
        if (o.thinks_per_experience == ThinkOptions::parameters_thinks) o.thinks_per_experience = parameters.thinks;
        o.think_batch = std::max(1, o.think_batch);
        o.publish_every = std::max(1, o.publish_every);
        return o;
      }()),
      learner_(state_size, action_size, parameters, options.replay_growth),
      monitor_(parameters.divergence),
      queue_(state_size, action_size, std::max<std::size_t>(1, queue_capacity)),
      scratch_(state_size, action_size),
      greedy_(static_cast<std::size_t>(action_size)) {
  remember_weights();
  publish_counts();
}

int ReplayRate::allowance(Clock::time_point now) noexcept {
  if (rate_ <= 0.0) return std::numeric_limits<int>::max();
  const double elapsed = std::chrono::duration<double>(now - last_).count();
  last_ = now;
  tokens_ = std::min(tokens_ + rate_ * std::max(0.0, elapsed), std::max(1.0, 0.1 * rate_));
  return tokens_ >= 1.0 ? static_cast<int>(std::min(tokens_, 1e9)) : 0;
}

ThinkEngine::Round ThinkEngine::step(ReplayRate& rate, ReplayRate::Clock::time_point now) noexcept {
  const std::uint64_t before = learner_.counters().replays;
  const Round round = step(rate.allowance(now));
  rate.spent(learner_.counters().replays - before);
  return round;
}

ThinkEngine::Round ThinkEngine::step(int allowance) noexcept {
  Round round;
  bool stored = false;
  while (queue_.pop(scratch_)) {
    round.worked = true;
    // §7.6.2: the value of the greedy action in each state acted in; a
    // sustained run above the threshold resets the weights, keeping the
    // experiences. Watched here rather than at act time so that it happens
    // at the same point of the learning whichever thread acts.
    ActResult acted;
    if (learner_.greedy(scratch_.state, greedy_, &acted) == Status::ok &&
        monitor_.observe(acted.value, learner_.divergence_limit())) {
      reset_weights();
    }
    const Status s = learner_.learn(scratch_.view());  // Fig 3.7 step i
    if (s == Status::ok) {
      stored = true;
      if (options_.score_fresh) {
        // Scored before train_newest: by weights that have never seen it.
        if (const double error = learner_.error_of(scratch_.view()); std::isfinite(error)) {
          fresh_squares_[fresh_next_] = error * error;
          fresh_next_ = (fresh_next_ + 1) % kFreshScores;
          fresh_count_ = std::min(fresh_count_ + 1, kFreshScores);
        }
      }
      const std::uint64_t before = learner_.counters().replays;
      learner_.train_newest(scratch_.view());
      const std::uint64_t newest = learner_.counters().replays - before;  // 0 or 1
      since_publish_ += newest;
      if (options_.budgeted()) {
        // The newest's training is done, not owed: the budget covers it and the thinks.
        budget_ += static_cast<std::uint64_t>(options_.thinks_per_experience) + newest;
      }
    } else {
      refused_[static_cast<std::size_t>(s)].fetch_add(1, std::memory_order_relaxed);
    }
  }
  int batch = std::min(options_.think_batch, std::max(0, allowance));
  if (options_.budgeted()) {
    const std::uint64_t done = learner_.counters().replays;
    batch = budget_ > done ? static_cast<int>(std::min<std::uint64_t>(budget_ - done, batch)) : 0;
  }
  const int replayed = batch > 0 ? learner_.think(batch) : 0;  // Figs 3.8, 3.9
  if (replayed > 0) {
    round.worked = true;
    since_publish_ += static_cast<std::uint64_t>(replayed);
  }
  if (round.worked) keep_finite();
  const bool budget_met = options_.budgeted() && learner_.counters().replays >= budget_;
  // While an online scaling watches, nothing is replayed; a budgeted engine
  // still publishes what it stored, which is what a lockstep client waits for.
  const bool watching = options_.budgeted() && stored && !learner_.scaling_fixed();
  round.publish_due = reset_pending_ || since_publish_ >= static_cast<std::uint64_t>(options_.publish_every) ||
                      (budget_met && since_publish_ > 0) || watching;
  publish_counts();
  return round;
}

bool ThinkEngine::run_until_idle() noexcept {
  bool due = false;
  do {
    due = step().publish_due || due;
  } while (!idle());
  return due;
}

bool ThinkEngine::idle() const noexcept {
  // An online scaling that still watches owes its replays until it is fixed.
  return queue_.size() == 0 &&
         (!options_.budgeted() || learner_.counters().replays >= budget_ || !learner_.scaling_fixed());
}

Status ThinkEngine::preload(const ExperienceView& experience) noexcept {
  const Status s = learner_.learn(experience);
  if (s != Status::ok) {
    refused_[static_cast<std::size_t>(s)].fetch_add(1, std::memory_order_relaxed);
  } else if (options_.budgeted()) {
    budget_ += static_cast<std::uint64_t>(options_.thinks_per_experience);  // thought about like any other
  }
  publish_counts();
  return s;
}

SnapshotError ThinkEngine::restore(const Snapshot& snapshot) noexcept {
  const std::uint64_t done = learner_.counters().replays;
  const std::uint64_t owed = budget_ > done ? budget_ - done : 0;
  const SnapshotError e = learner_.restore(snapshot);
  if (e == SnapshotError::ok) {
    remember_weights();
    forget_fresh_scores();
    budget_ = learner_.counters().replays + owed;
    reset_pending_ = true;  // publish the restored weights
  }
  publish_counts();
  return e;
}

SnapshotError ThinkEngine::adopt(const Snapshot& weights, double alpha) noexcept {
  const SnapshotError e = learner_.adopt(weights, alpha);
  if (e == SnapshotError::ok) {
    remember_weights();
    forget_fresh_scores();
    reset_pending_ = true;  // publish the adopted weights
  }
  return e;
}

double ThinkEngine::fresh_error() const noexcept {
  if (fresh_count_ == 0) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0.0;
  for (std::size_t i = 0; i < fresh_count_; ++i) sum += fresh_squares_[i];
  return std::sqrt(sum / static_cast<double>(fresh_count_));
}

void ThinkEngine::settle_budget() noexcept {
  budget_ = learner_.counters().replays;
  publish_counts();
}

void ThinkEngine::reset_weights() noexcept {
  learner_.reset_weights(monitor_.trigger_value(), monitor_.trigger_limit());
  monitor_.reset();
  remember_weights();
  forget_fresh_scores();
  reset_pending_ = true;  // publish the fresh weights at once
  publish_counts();
}

void ThinkEngine::remember_weights() noexcept {
  const std::span<const double> w = learner_.network().parameters();
  last_finite_.assign(w.begin(), w.end());  // the size never changes: no allocation after the first
}

void ThinkEngine::keep_finite() noexcept {
  const std::span<double> w = learner_.network().parameters();
  if (std::all_of(w.begin(), w.end(), [](double v) { return std::isfinite(v); })) {
    std::copy(w.begin(), w.end(), last_finite_.begin());
    return;
  }
  // A reward or state far outside what the network can represent (a raw
  // reward of 1e308 with the transform off) overflowed the training. Acting
  // on, publishing or saving such weights would be worse than losing this
  // round's learning.
  std::copy(last_finite_.begin(), last_finite_.end(), w.begin());
  learner_.weights_replaced();  // the modern learner's training networks follow
  monitor_.reset();
  ++nonfinite_restores_;
  reset_pending_ = true;  // publish the restored weights
}

void ThinkEngine::publish_counts() noexcept {
  const LearnerCounters& c = learner_.counters();
  stored_.store(c.experiences_stored, std::memory_order_relaxed);
  overwritten_.store(learner_.replay().overwritten(), std::memory_order_relaxed);
  replays_.store(c.replays, std::memory_order_relaxed);
  budget_seen_.store(budget_, std::memory_order_relaxed);
  resets_.store(c.divergence_resets, std::memory_order_relaxed);
  nonfinite_.store(nonfinite_restores_, std::memory_order_relaxed);
  saturated_.store(c.rewards_saturated, std::memory_order_relaxed);
  outside_.store(c.inputs_outside, std::memory_order_relaxed);
  divergence_value_.store(c.divergence_value, std::memory_order_relaxed);
  divergence_limit_.store(c.divergence_limit, std::memory_order_relaxed);
  widened_.store(c.scaling_widened, std::memory_order_relaxed);
  replay_bytes_.store(learner_.replay().bytes(), std::memory_order_relaxed);
  updates_.store(c.updates, std::memory_order_relaxed);
  updates_skipped_.store(c.updates_skipped, std::memory_order_relaxed);
}

ThinkCounters ThinkEngine::counters() const noexcept {
  ThinkCounters c;
  c.stored = stored_.load(std::memory_order_relaxed);
  c.replay_overwritten = overwritten_.load(std::memory_order_relaxed);
  for (std::size_t i = 0; i < c.refused.size(); ++i) c.refused[i] = refused_[i].load(std::memory_order_relaxed);
  c.queue_dropped = queue_.dropped();
  c.replays = replays_.load(std::memory_order_relaxed);
  c.budget = budget_seen_.load(std::memory_order_relaxed);
  c.divergence_resets = resets_.load(std::memory_order_relaxed);
  c.nonfinite_restores = nonfinite_.load(std::memory_order_relaxed);
  c.rewards_saturated = saturated_.load(std::memory_order_relaxed);
  c.inputs_outside = outside_.load(std::memory_order_relaxed);
  c.divergence_value = divergence_value_.load(std::memory_order_relaxed);
  c.divergence_limit = divergence_limit_.load(std::memory_order_relaxed);
  c.scaling_widened = widened_.load(std::memory_order_relaxed);
  c.replay_bytes = replay_bytes_.load(std::memory_order_relaxed);
  c.updates = updates_.load(std::memory_order_relaxed);
  c.updates_skipped = updates_skipped_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace wirefit
