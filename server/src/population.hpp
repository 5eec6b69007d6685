#pragma once
// Population-based training across think servers (PROTOCOL.md §9; off by
// default): for each session, a client of the session inside this server
// follows the best of the other servers (their quality figures, HEARTBEAT
// §4), and every interval a session whose figure lags the best one's by
// more than a fifth takes that server's weights and perturbs its learning
// rate by a factor of 0.8 or 1.25.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "core.hpp"
#include "wirefit/client.hpp"
#include "wirefit/common/workers.hpp"
#include "wirefit/server/options.hpp"

namespace wirefit::server {

class Population {
 public:
  /// `ignore` tells the transport to take nothing from a sender id (this
  /// server's own clients, which would find this server on a bus too).
  Population(const ServerOptions& options, Core& core, std::function<void(std::uint32_t)> ignore);
  ~Population();
  void start();
  void stop();  // idempotent

  /// How many times a session here took better weights, and the rounds run.
  std::uint64_t adopted() const noexcept { return adopted_.load(std::memory_order_relaxed); }
  std::uint64_t rounds() const noexcept { return rounds_.load(std::memory_order_relaxed); }

  /// A session lags when its figure exceeds the best by this factor.
  static constexpr double kLag = 1.2;

 private:
  void loop();
  void round();

  ServerOptions options_;
  Core& core_;
  std::function<void(std::uint32_t)> ignore_;
  std::map<std::uint32_t, std::unique_ptr<Client>> peers_;  // per session: a client of the other servers
  struct Idle {
    std::uint64_t stored = 0;  // the session's experiences stored at the last round
    int rounds = 0;            // rounds since that changed
  };
  std::map<std::uint32_t, Idle> idle_;
  std::mt19937_64 rng_{std::random_device{}()};
  std::mutex mutex_;  // the rounds' wait
  std::condition_variable wake_;
  Workers workers_;  // the thread of the rounds
  std::atomic<std::uint64_t> adopted_{0}, rounds_{0};
};

}  // namespace wirefit::server
