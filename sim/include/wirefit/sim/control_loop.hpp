#pragma once
/// @file
/// The control loop of Fig 3.7 for any plant: an arbiter chooses the
/// behaviour that drives the step, its controller acts, the plant's safety
/// system may veto (§5.4), the plant steps, and every behaviour's controller
/// observes the step in its own terms ("learning from other behaviours",
/// §2.4.2 and §6.6). A task is the case of one behaviour and one controller.

#include <chrono>
#include <cstdint>
#include <functional>
#include <vector>

#include "wirefit/sim/plant.hpp"

namespace wirefit::sim {

/// Chooses the behaviour that drives the next step, from the plant as it is now.
using Arbiter = std::function<int(const Plant&)>;

/// Run one plant: measure every behaviour, let the arbiter's behaviour act,
/// veto, apply for one control period (paced when `realtime`), and hand the
/// step to the controllers. The driving controller of a vetoed step observes
/// it with `observe_vetoed`, and so does a step whose action the driving
/// controller's own filter changed (`Controller::filtered_proposal`: the
/// filter is the robot's safety system too, §5.4); the others observe the
/// executed action. A
/// behaviour whose state was invalid before the step observes it flagged
/// invalid (its learner learns nothing from it, §5.1).
class ControlLoop {
 public:
  /// Which behaviours learn from a step another behaviour drove.
  enum class Sharing {
    all,         ///< every behaviour observes every step (§6.6), the default
    driver_only  ///< only the driving behaviour observes its steps
  };
  /// One controller per behaviour, in behaviour order; they must outlive the
  /// loop. Without an arbiter behaviour 0 always drives. Throws
  /// std::invalid_argument when the controllers do not match the plant.
  ControlLoop(Plant& plant, std::vector<Controller*> controllers, Arbiter arbiter = {},
              bool realtime = false, Sharing sharing = Sharing::all);
  /// A plant with one behaviour driven by one controller.
  ControlLoop(Plant& plant, Controller& controller, bool realtime = false)
      : ControlLoop(plant, std::vector<Controller*>{&controller}, {}, realtime) {}
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  /// One control step; returns the behaviour that drove it. Throws
  /// std::out_of_range if the arbiter names no behaviour.
  int step();
  /// Pace `realtime` steps at this period instead of the plant's control
  /// period (the plant still integrates its own period per step).
  void set_pace(double seconds);
  /// Behaviour b's result of the last step.
  const StepResult& result(int behaviour = 0) const {
    return results_.at(static_cast<std::size_t>(behaviour));
  }
  /// Whether the last step was vetoed, and what was executed.
  bool last_vetoed() const noexcept { return last_vetoed_; }
  std::span<const double> last_executed() const noexcept { return actual_; }
  /// What the driver proposed in the last step, before its own filter and the plant's veto.
  std::span<const double> last_proposal() const noexcept { return proposal_; }
  /// Whether the driver's own filter changed its last action.
  bool last_filtered() const noexcept { return last_filtered_; }

  /// Per behaviour: steps it drove, steps on which its state was invalid,
  /// its irrelevant and terminal transitions; and for the loop, the steps,
  /// the vetoed steps and the steps the driver's own filter changed.
  struct Counts {
    std::uint64_t steps = 0, vetoed = 0, filtered = 0;
    std::vector<std::uint64_t> driven, invalid, irrelevant, terminal;
  };
  const Counts& counts() const noexcept { return counts_; }

 private:
  Plant& plant_;
  std::vector<Controller*> controllers_;
  Arbiter arbiter_;
  bool realtime_;
  Sharing sharing_;
  std::chrono::steady_clock::duration period_;
  std::chrono::steady_clock::time_point start_;
  std::vector<std::vector<double>> states_;
  std::vector<char> valid_;
  std::vector<StepResult> results_;
  std::vector<double> action_, actual_, proposal_;
  bool last_vetoed_ = false, last_filtered_ = false;
  Counts counts_;
};

}  // namespace wirefit::sim
