#include "wirefit/client.hpp"

// The Client facade (wirefit/client.hpp): options checked, the backend chosen (backend.hpp), the
// action filter applied.

#include <algorithm>
#include <random>
#include <stdexcept>
#include <thread>

#include "backend.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit {

std::string ActionFilter::validate(int action_size) const {
  const auto n = static_cast<std::size_t>(action_size);
  if (lower.size() != upper.size() || (!lower.empty() && lower.size() != n)) {
    return "action limits need " + std::to_string(action_size) + " lower and upper values";
  }
  for (std::size_t i = 0; i < lower.size(); ++i) {
    if (!(lower[i] >= -1.0 && upper[i] <= 1.0 && lower[i] <= upper[i])) {
      return "action limit " + std::to_string(i) + " must satisfy -1 <= lower <= upper <= 1";
    }
  }
  if (!(max_change >= 0.0)) return "max_change must be non-negative";
  return {};
}

Client::Client(const ClientOptions& options)
    : state_size_(options.state_size),
      action_size_(options.action_size),
      filter_(options.filter),
      proposed_(static_cast<std::size_t>(std::max(0, options.action_size))),
      previous_(static_cast<std::size_t>(std::max(0, options.action_size))) {
  if (options.state_size < 1 || options.action_size < 1) {
    throw std::invalid_argument("state and action sizes must be positive");
  }
  if (const std::string problem = filter_.validate(action_size_); !problem.empty()) {
    throw std::invalid_argument(problem);
  }
  if (!options.servers.empty() && options.key.has_value() == options.insecure) {
    throw std::invalid_argument(options.insecure ? "a key and insecure exclude each other"
                                                 : "a remote client needs the session's key (ClientOptions::key) "
                                                   "or insecure on a trusted network");
  }
  // PROTOCOL.md §8: every robot of a session holds its key, so a keyed robot that pins nothing
  // can be driven by any of them; that is a choice, never a default.
  if (!options.servers.empty() && options.key && options.server_public_key.has_value() == options.unpinned) {
    throw std::invalid_argument(
        options.unpinned ? "server_public_key and unpinned exclude each other"
                         : "a keyed remote client pins its server's public key (ClientOptions::server_public_key, "
                           "the FILE.pub of wirefit-keygen --signing) or says unpinned: otherwise any holder of the "
                           "session key could drive this robot");
  }
  if (!options.servers.empty() && options.insecure && (options.server_public_key || options.unpinned)) {
    throw std::invalid_argument("pinning (server_public_key, unpinned) needs the session's key, not insecure");
  }
  if (options.max_datagram < proto::kOverhead + proto::kTagSize + proto::kBatchHeaderSize +
                                 proto::experience_record_size(options.state_size, options.action_size) ||
      options.max_datagram > proto::kMaxDatagram) {
    throw std::invalid_argument("max_datagram must hold at least one experience and at most " +
                                std::to_string(proto::kMaxDatagram) + " bytes");
  }
  if (!options.servers.empty() &&
      options.max_datagram < proto::kOverhead + proto::kTagSize +
                                 proto::hello_size(options.parameters, static_cast<std::size_t>(options.state_size))) {
    // A fixed scaling's state block travels in HELLO (PROTOCOL.md §4).
    throw std::invalid_argument("a HELLO with a fixed scaling of " + std::to_string(options.state_size) +
                                " state components does not fit max_datagram (" +
                                std::to_string(options.max_datagram) + " bytes)");
  }
  if (options.servers.empty()) {
    backend_ = make_local_backend(options);
  } else {
    std::uint32_t id = options.client_id;
    while (id == 0) id = std::random_device{}();
    backend_ = make_remote_backend(options, id);
  }
}

Client::~Client() = default;

bool Client::apply_filter(std::span<double> action) noexcept {
  // §5.4: the robot side limits what it executes, whatever the learner proposes.
  bool changed = false;
  for (std::size_t i = 0; i < action.size(); ++i) {
    double a = action[i];
    if (!filter_.lower.empty()) a = std::clamp(a, filter_.lower[i], filter_.upper[i]);
    if (filter_.max_change > 0.0 && have_previous_) {
      a = std::clamp(a, previous_[i] - filter_.max_change, previous_[i] + filter_.max_change);
    }
    changed = changed || a != action[i];
    action[i] = a;
  }
  return changed;
}

Status Client::act(std::span<const double> state, std::span<double> action,
                   ClientActResult* result) noexcept {
  return choose(state, action, true, result);
}

Status Client::greedy(std::span<const double> state, std::span<double> action,
                      ClientActResult* result) noexcept {
  return choose(state, action, false, result);
}

Status Client::choose(std::span<const double> state, std::span<double> action, bool explore,
                      ClientActResult* result) noexcept {
  if (static_cast<int>(action.size()) != action_size_) return Status::wrong_size;
  ActResult base;
  const Status s = explore ? backend_->act(state, proposed_, &base) : backend_->greedy(state, proposed_, &base);
  if (s != Status::ok) {
    act_errors_.fetch_add(1, std::memory_order_relaxed);
    return s;
  }
  std::copy(proposed_.begin(), proposed_.end(), action.begin());
  const bool filtered = apply_filter(action);
  if (filtered) filtered_.fetch_add(1, std::memory_order_relaxed);
  std::copy(action.begin(), action.end(), previous_.begin());
  have_previous_ = true;
  if (result != nullptr) {
    static_cast<ActResult&>(*result) = base;
    result->filtered = filtered;
  }
  return Status::ok;
}

Status Client::learn(const ExperienceView& experience) noexcept { return backend_->learn(experience); }

Status Client::learn_vetoed(const VetoedExperience& v) noexcept {
  const ExperienceView actual{v.state, v.actual, v.next_state, v.reward_actual, v.terminal};     // Eq 5.1
  const ExperienceView proposed{v.state, v.proposed, v.next_state, v.reward_proposed, v.terminal};  // Eq 5.4
  // Check both first so that a refusal learns neither (the refused one is counted).
  if (backend_->check(actual) != Status::ok) return learn(actual);
  if (backend_->check(proposed) != Status::ok) return learn(proposed);
  const std::array<ExperienceView, 2> both{actual, proposed};
  const Status s = backend_->learn_all(both);
  if (s == Status::ok) vetoes_.fetch_add(1, std::memory_order_relaxed);
  return s;
}

bool Client::wait_for_weights(std::chrono::milliseconds timeout) {
  return backend_->wait_for_weights(timeout);
}

bool Client::wait_for_server(std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!stats().server_alive && remote()) {
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

Snapshot Client::snapshot() const { return backend_->snapshot(); }

SnapshotError Client::save_weights(const std::string& path) const { return save_snapshot(path, snapshot()); }

ClientStats Client::stats() const noexcept {
  ClientStats s;
  backend_->fill(s);
  s.filtered = filtered_.load(std::memory_order_relaxed);
  s.vetoes = vetoes_.load(std::memory_order_relaxed);
  s.act_errors = act_errors_.load(std::memory_order_relaxed);
  return s;
}

bool Client::remote() const noexcept { return backend_->remote(); }

bool Client::set_replay_transform(const ReplayTransform* transform) {
  return backend_->set_replay_transform(transform);
}

}  // namespace wirefit
