#include "wirefit/sim/protocol.hpp"

namespace wirefit::sim {

ControlLoop::ControlLoop(Task& task, Controller& controller, bool realtime)
    : plant_(task), loop_(plant_, {&controller}, {}, realtime) {}

StepResult ControlLoop::step() {
  loop_.step();
  return loop_.result(0);
}

void ControlLoop::account(RunResult& run) const noexcept {
  const BehaviourLoop::Counts& c = loop_.counts();
  run.steps = c.steps;
  run.invalid = c.invalid[0];
  run.irrelevant = c.irrelevant[0];
  run.terminal = c.terminal[0];
  run.vetoed = c.vetoed;
}

}  // namespace wirefit::sim
