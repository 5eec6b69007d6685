#include "wirefit/sim/controllers.hpp"

#include <stdexcept>

#include "wirefit/link/url.hpp"

namespace wirefit::sim {
namespace {

// Lockstep: how long a step may wait for the learner's weights before it
// goes on without them (counted as weight_wait_timeouts). Far above any
// step's thinking on a loaded machine, so that only a lost datagram or a
// dead server ends a wait.
constexpr std::chrono::seconds kLockstepWait{10};

}  // namespace

std::string parse_agent(const std::string& text, Agent& out) {
  out.servers.clear();
  if (text == "local") return {};
  std::vector<link::Url> urls;
  if (std::string problem = link::parse_url_list(text, urls); !problem.empty()) {
    return "--agent: " + problem + " (use local, udp://HOST:PORT[,udp://HOST:PORT...] or dds://DOMAIN/PARTITION)";
  }
  for (const link::Url& url : urls) {
    if (url.scheme == link::Scheme::mem) return "--agent: '" + url.text() + "' is a bus inside one process";
    // PROTOCOL.md §9: one partition, where the servers are found.
    if (url.scheme == link::Scheme::dds && urls.size() > 1) return "--agent: one dds://DOMAIN/PARTITION, or udp:// servers";
    out.servers.push_back(url.text());
  }
  return {};
}

LearnerController::LearnerController(int state_size, int action_size,
                                     const LearnerParameters& parameters,
                                     std::unique_ptr<ReplayTransform> transform, const Agent& agent,
                                     const ActionFilter& filter, const SanityLimits& limits)
    : transform_(std::move(transform)) {
  ClientOptions options;
  options.state_size = state_size;
  options.action_size = action_size;
  options.filter = filter;
  options.state_limits = limits;
  if (!limits.lower.empty()) {
    options.state_limits.lower.resize(static_cast<std::size_t>(state_size), -1.0);
    options.state_limits.upper.resize(static_cast<std::size_t>(state_size), 1.0);
  }
  options.parameters = parameters;
  options.servers = agent.servers;
  options.session = agent.session;
  options.key = agent.key;
  options.insecure = !agent.key.has_value();
  options.server_public_key = agent.server_public_key;
  options.unpinned = agent.unpinned;
  options.follow_best = agent.follow_best;
  options.local.thinks_per_experience = parameters.thinks;  // also the real-time cap
  options.local.publish_every = parameters.thinks;
  lockstep_ = agent.lockstep;
  options.local.priority = agent.think_priority;
  client_ = std::make_unique<Client>(options);
  const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(
      std::chrono::duration<double>(agent.server_wait_seconds));
  if (client_->remote() && !client_->wait_for_server(wait)) {
    throw std::runtime_error("no think server answered at " + agent.servers.front() +
                             " (is wirefit-server running there?)");
  }
  if (transform_ && !client_->set_replay_transform(transform_.get())) {
    throw std::invalid_argument("replay transforms (phantom targets, mirroring) need --agent local");
  }
}

void LearnerController::act(std::span<const double> state, std::span<double> action) {
  ClientActResult result;
  const Status s = evaluating_ ? client_->greedy(state, action, &result) : client_->act(state, action, &result);
  filtered_ = s == Status::ok && result.filtered;
}

void LearnerController::observe(std::span<const double> state, std::span<const double> action,
                                std::span<const double> next_state, const StepResult& result,
                                bool state_valid) {
  if (evaluating_) return;
  const ExperienceView e{state, action, next_state, result.reward, result.terminal,
                         !state_valid, result.irrelevant};
  if (client_->learn(e) == Status::ok && lockstep_) client_->wait_for_weights(kLockstepWait);
}

void LearnerController::observe_vetoed(std::span<const double> state,
                                       std::span<const double> proposed,
                                       std::span<const double> actual,
                                       std::span<const double> next_state, const StepResult& result,
                                       double proposed_reward, bool state_valid) {
  if (evaluating_) return;
  if (executed_only_ || !state_valid || result.irrelevant) {  // invalid ones: refused and counted
    observe(state, actual, next_state, result, state_valid);
    return;
  }
  const VetoedExperience v{state,         proposed,        actual, next_state,
                           result.reward, proposed_reward, result.terminal};
  if (client_->learn_vetoed(v) == Status::ok && lockstep_) client_->wait_for_weights(kLockstepWait);
}

}  // namespace wirefit::sim
