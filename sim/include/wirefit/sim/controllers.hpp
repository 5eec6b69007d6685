#pragma once
/// @file
/// Controllers that drive any task: the learner (act-learn-think-MT), and a
/// uniformly random controller (the "no progress" reference of §4.2).

#include <memory>

#include "wirefit/common/random.hpp"
#include "wirefit/common/threaded_learner.hpp"
#include "wirefit/sim/task.hpp"

namespace wirefit::sim {

class RandomController final : public Controller {
 public:
  explicit RandomController(std::uint64_t seed) : rng_(seed) {}
  void act(const Task&, std::span<double> action) override {
    for (double& a : action) a = rng_.uniform(-1.0, 1.0);
  }

 private:
  Rng rng_;
};

/// The embedded default (`--agent local`): the act-learn-think-MT learner,
/// thinking `thinks` replays per stored experience in its own thread
/// (simulation time waits for them, so results follow the thesis's fixed
/// thinks per action).
class LearnerController final : public Controller {
 public:
  /// `transform` (optional) rewrites replays: phantom targets, mirroring (§2.4.1).
  LearnerController(int state_size, int action_size, const LearnerParameters& parameters,
                    std::unique_ptr<ReplayTransform> transform = nullptr);
  ~LearnerController() override;
  void act(const Task& task, std::span<double> action) override;
  void observe(std::span<const double> state, std::span<const double> action,
               std::span<const double> next_state, const StepResult& result,
               bool state_valid) override;
  ThreadedLearner& learner() noexcept { return *learner_; }

 private:
  std::unique_ptr<ReplayTransform> transform_;  // outlives the think thread
  std::unique_ptr<ThreadedLearner> learner_;
};

}  // namespace wirefit::sim
