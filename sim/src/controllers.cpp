#include "wirefit/sim/controllers.hpp"

namespace wirefit::sim {

LearnerController::LearnerController(int state_size, int action_size,
                                     const LearnerParameters& parameters,
                                     std::unique_ptr<ReplayTransform> transform)
    : transform_(std::move(transform)) {
  ThreadedOptions options;
  options.thinks_per_experience = parameters.thinks;
  options.publish_every = parameters.thinks;
  learner_ = std::make_unique<ThreadedLearner>(state_size, action_size, parameters, options);
  if (transform_) learner_->set_replay_transform(transform_.get());
  learner_->start();
}

LearnerController::~LearnerController() { learner_->stop(); }

void LearnerController::act(const Task& task, std::span<double> action) {
  learner_->act(task.state(), action);
}

void LearnerController::observe(std::span<const double> state, std::span<const double> action,
                                std::span<const double> next_state, const StepResult& result,
                                bool state_valid) {
  const ExperienceView e{state, action, next_state, result.reward, result.terminal,
                         !state_valid, result.irrelevant};
  if (learner_->learn(e) == Status::ok) learner_->wait_until_thought();
}

}  // namespace wirefit::sim
