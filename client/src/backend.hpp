#pragma once
/// @file
/// Where a Client acts and learns (private to the client library): in
/// process (local_backend.cpp: act-learn-think-MT, §5.3) or on think servers
/// (remote_backend.cpp: act here, experiences out through a transport,
/// weights back). client.cpp is the facade over either.

#include <chrono>
#include <memory>
#include <span>

#include "wirefit/client.hpp"

namespace wirefit {

/// Where acting and learning happen.
class Client::Backend {
 public:
  virtual ~Backend() = default;
  virtual Status act(std::span<const double> state, std::span<double> action,
                     ActResult* result) noexcept = 0;
  virtual Status greedy(std::span<const double> state, std::span<double> action,
                        ActResult* result) noexcept = 0;
  virtual Status learn(const ExperienceView& experience) noexcept = 0;
  /// Learn checked experiences that belong together (a vetoed step's two).
  virtual Status learn_all(std::span<const ExperienceView> experiences) noexcept {
    for (const ExperienceView& e : experiences) {
      if (const Status s = learn(e); s != Status::ok) return s;
    }
    return Status::ok;
  }
  /// The checks `learn` makes, without learning or counting.
  virtual Status check(const ExperienceView& experience) const noexcept = 0;
  virtual bool wait_for_weights(std::chrono::milliseconds timeout) = 0;
  virtual Snapshot snapshot() const = 0;
  virtual void fill(ClientStats& stats) const noexcept = 0;
  virtual bool set_replay_transform(const ReplayTransform* transform) = 0;
  virtual bool remote() const noexcept = 0;
};

/// Read and check a starting snapshot; throws std::runtime_error naming the problem.
Snapshot load_initial(const ClientOptions& o);

/// In process: a ThreadedLearner. Throws as the Client constructor documents.
std::unique_ptr<Client::Backend> make_local_backend(const ClientOptions& o);
/// On servers (`o.servers`), as client `client_id`. Throws as the Client constructor documents.
std::unique_ptr<Client::Backend> make_remote_backend(const ClientOptions& o, std::uint32_t client_id);

}  // namespace wirefit
