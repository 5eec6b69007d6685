#pragma once
/// @file
/// Controllers that drive any task: the learner (through wirefit::Client,
/// in process or against think servers), and a uniformly random controller
/// (the "no progress" reference of §4.2).

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "wirefit/client.hpp"
#include "wirefit/common/random.hpp"
#include "wirefit/common/replay_transform.hpp"
#include "wirefit/sim/plant.hpp"

namespace wirefit::sim {

class RandomController final : public Controller {
 public:
  explicit RandomController(std::uint64_t seed) : rng_(seed) {}
  void act(std::span<const double>, std::span<double> action) override {
    for (double& a : action) a = rng_.uniform(-1.0, 1.0);
  }

 private:
  Rng rng_;
};

/// Where the learner thinks: in process (`--agent local`, the embedded
/// default) or on think servers (`--agent udp://H:P[,udp://H:P…]`).
struct Agent {
  std::vector<std::string> servers;  ///< empty: in process
  std::uint32_t session = 1;
  /// How long to wait for the first server's answer. 30 s covers a server
  /// starting on a loaded machine, so that only an absent server ends a run.
  double server_wait_seconds = 30.0;
  std::optional<proto::Key> key;  ///< the session's key; none: insecure (PROTOCOL.md §8)
  /// A deployment's master key (wirefit-sim --master-key): each run's key is
  /// derived for its session (proto::session_key), as the server derives it.
  std::optional<proto::Key> master_key;
  std::optional<proto::Key> server_public_key;  ///< apply only snapshots this key signed
  bool unpinned = false;  ///< keyed, no server_public_key: any holder of the key may drive it (ClientOptions::unpinned)
  bool follow_best = false;  ///< follow the server with the best quality figure (ClientOptions::follow_best)
  /// Lockstep: each step waits until the learner has thought its `thinks`
  /// about everything learned. Off (wirefit-sim --realtime), the loop never
  /// waits and thinking runs beside it within its budget, as on a robot.
  bool lockstep = true;
  /// In process: the think thread's priority (idle, a robot's spare cycles, by default).
  ThinkPriority think_priority = ThinkPriority::idle;
};

/// Parse `local` or a comma-separated list of udp:// URLs. Returns what is wrong, or "".
std::string parse_agent(const std::string& text, Agent& out);

/// The learner as a controller: a wirefit::Client, thinking `thinks` replays
/// per stored experience (simulation time waits for them, so results follow
/// the thesis's fixed thinks per action; a server must run --budgeted).
class LearnerController final : public Controller {
 public:
  /// `transform` (optional, in process only) rewrites replays: phantom
  /// targets, mirroring (§2.4.1). `filter` and `limits` are the client's
  /// safety filter and sanity limits (§5.4, §6.7.1); limits shorter than the
  /// state are extended with [-1, 1] (the pending commands of delays).
  LearnerController(int state_size, int action_size, const LearnerParameters& parameters,
                    std::unique_ptr<ReplayTransform> transform = nullptr, const Agent& agent = {},
                    const ActionFilter& filter = {}, const SanityLimits& limits = {});
  void act(std::span<const double> state, std::span<double> action) override;
  void observe(std::span<const double> state, std::span<const double> action,
               std::span<const double> next_state, const StepResult& result,
               bool state_valid) override;
  /// Learns Eq 5.1 and Eq 5.4 (§5.4) through `Client::learn_vetoed`, or
  /// Eq 5.1 alone after `learn_executed_only()`; an invalid state or an
  /// irrelevant transition learns nothing (counted).
  void observe_vetoed(std::span<const double> state, std::span<const double> proposed,
                      std::span<const double> actual, std::span<const double> next_state,
                      const StepResult& result, double proposed_reward, bool state_valid) override;
  /// The learner's action before the client's acceleration filter, when the filter changed it.
  std::span<const double> filtered_proposal() const noexcept override {
    return filtered_ ? client_->last_proposed() : std::span<const double>{};
  }
  /// While evaluating: act greedily (`Client::greedy`, no exploration) and learn nothing.
  void set_evaluating(bool on) override { evaluating_ = on; }
  Client& client() noexcept { return *client_; }
  /// For comparison (§5.4): learn only the executed action of a vetoed step,
  /// which lets the refused action's value rise unchecked.
  void learn_executed_only() noexcept { executed_only_ = true; }

 private:
  bool executed_only_ = false;
  bool evaluating_ = false;
  bool filtered_ = false;
  bool lockstep_ = true;
  std::unique_ptr<ReplayTransform> transform_;  // outlives the think thread
  std::unique_ptr<Client> client_;
};

}  // namespace wirefit::sim
