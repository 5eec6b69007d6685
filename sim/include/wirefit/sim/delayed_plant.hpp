#pragma once
/// @file
/// Sensing and actuation delays around any plant. A real robot sees the world
/// late (image acquisition and processing, §7.2) and its motors obey late;
/// the thesis's learner compensates by predicting (the abstract; "Elimination
/// of delays", §7.5). `DelayedPlant` puts any plant (a task too) behind
/// both pipelines without the plant knowing.

#include <cstddef>
#include <string>
#include <vector>

#include "wirefit/sim/plant.hpp"

namespace wirefit::sim {

/// A sensor faster than the rest: components [first, first + count) of
/// behaviour `behaviour`'s observation are `delay` steps old, fewer than
/// `Delays::sensing` (joint encoders beside a camera, §7.2).
struct SensorDelay {
  int behaviour = 0;
  int first = 0;
  int count = 1;
  int delay = 0;
};

/// Delays in control periods.
struct Delays {
  int sensing = 0;    ///< what the robot senses (state, validity, reward, flags) is this many steps old
  int actuation = 0;  ///< a command reaches the plant this many steps after it was given
  /// Append to the state the commands whose effect the delivered observation
  /// cannot show yet (the last sensing + actuation ones, oldest first), so
  /// that the delayed state stays Markov. The thesis's states carry the last
  /// command for the same reason (the previous thrusts, §3.4; the joint
  /// velocity, Fig 7.6).
  bool pending_commands_in_state = true;
  /// State components read from faster sensors. Validity, reward and the
  /// flags still arrive `sensing` steps late: they come from the slowest
  /// sensor (the camera, on the thesis's robots).
  std::vector<SensorDelay> faster;
  static constexpr int kMax = 1000;
  /// Empty when usable; otherwise what is wrong. `faster` is checked against
  /// the plant's shape where one is given (`DelayedPlant` does).
  std::string validate() const;
  /// State components added for a plant with `action_size` actions.
  int extra_state(int action_size) const noexcept {
    return pending_commands_in_state ? (sensing + actuation) * action_size : 0;
  }
};

/// A plant seen through the delays. Sensing: everything the plant reports
/// for a step (each behaviour's observation, validity, reward, irrelevant
/// and terminal flags) is delivered `sensing` steps later, in order; the
/// first `sensing` steps after a (re)start deliver the starting observations
/// marked invalid, so nothing is learned from them (§5.1). When the plant
/// terminates (every behaviour reports terminal on one step) it is not
/// stepped again; the robot learns of the end `sensing` steps later, and the
/// commands given meanwhile go nowhere. Actuation: the plant receives the
/// command given `actuation` steps before, and rest (all zeros) while the
/// pipeline fills. With both delays 0 the plant is unchanged, exactly. Each
/// behaviour's state is its delivered observation, then (by default) the
/// pending commands, which the behaviours share: rest (zeros) after a
/// (re)start. Components of a faster sensor (`Delays::faster`) come from the
/// reading their own delay old (the starting observation until one exists).
///
/// Safety vetoes (§5.4) are the plant's and judge the command when it is
/// given. Not copyable; holds a reference to the plant, which must outlive it.
class DelayedPlant final : public Plant {
 public:
  /// Throws std::invalid_argument when `delays` is unusable.
  DelayedPlant(Plant& plant, const Delays& delays);
  DelayedPlant(const DelayedPlant&) = delete;
  DelayedPlant& operator=(const DelayedPlant&) = delete;

  std::string_view name() const noexcept override { return plant_.name(); }
  int behaviour_count() const noexcept override { return plant_.behaviour_count(); }
  std::string_view behaviour_name(int b) const noexcept override { return plant_.behaviour_name(b); }
  /// The plant's, plus `Delays::extra_state`.
  int state_size(int b) const noexcept override {
    return plant_.state_size(b) + delays_.extra_state(plant_.action_size());
  }
  int action_size() const noexcept override { return plant_.action_size(); }
  double control_period() const noexcept override { return plant_.control_period(); }
  /// Resets the plant, then `restart()`.
  void reset(std::uint64_t seed) override;
  std::span<const double> state(int b) const noexcept override;
  bool state_valid(int b) const noexcept override;
  void step(std::span<const double> action, std::span<StepResult> results) override;
  bool veto(std::span<const double> proposed, std::span<double> actual) override {
    return plant_.veto(proposed, actual);
  }
  double vetoed_reward(int b, std::span<const double> proposed, const StepResult& executed) const override {
    return plant_.vetoed_reward(b, proposed, executed);
  }

  /// Empty both pipelines and start sensing the plant as it is now. Call it
  /// after starting a new episode on the plant directly.
  void restart();
  /// Whether the last `step` advanced the plant (false once it has terminated).
  bool plant_stepped() const noexcept { return plant_stepped_; }
  const Delays& delays() const noexcept { return delays_; }

 private:
  struct Sensed {  // one reading of every behaviour
    std::vector<std::vector<double>> states;
    std::vector<char> valid;
    std::vector<StepResult> results;
  };
  void sense_into(Sensed& s) const;
  /// The reading `age` steps old: in flight, or the delivered one when none is newer.
  const Sensed& reading(int age) const noexcept;
  void compose_states() noexcept;

  Plant& plant_;
  Delays delays_;
  std::size_t behaviours_;
  // Ring buffers, allocated once: `in_flight_` holds up to sensing + 1
  // readings (oldest at in_head_); `commands_` the last commands given
  // (oldest at command_head_): `actuation` of them, or sensing + actuation
  // when the pending ones go into the state.
  std::vector<Sensed> in_flight_;
  std::size_t in_head_ = 0, in_count_ = 0;
  Sensed current_;
  std::vector<StepResult> stepped_;
  std::vector<double> commands_;
  std::size_t command_head_ = 0;
  std::vector<double> applied_;
  std::vector<std::vector<double>> states_;  // each behaviour's observation, then the pending commands
  bool finished_ = false, plant_stepped_ = false;
  int idle_steps_ = 0;  // steps since the plant last stepped (after its end)
};

}  // namespace wirefit::sim
