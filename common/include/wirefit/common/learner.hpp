#pragma once
/// @file
/// The WFNN Q-learner with advantage learning: one learning core that every
/// architecture of §5.1-5.3 drives.
///
/// | architecture       | calls                                                        |
/// |--------------------|--------------------------------------------------------------|
/// | learn              | `learn_act(experience, next action)` (Fig 5.1)                |
/// | act-learn          | `act`, then `learn_and_think` if the data is valid (Fig 5.2)  |
/// | act-learn-think    | `act`, `learn`, `think(n)`; `AdaptiveThinks` sizes n (Fig 5.4)|
/// | act-learn-think-MT | `ThreadedLearner` (Fig 5.5)                                   |
/// | act-learn-think-C/S| `wirefit::Client` (act) and `wirefit-server` (think), Fig 5.6 |

#include <array>
#include <limits>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "wirefit/common/actor.hpp"
#include "wirefit/common/divergence.hpp"
#include "wirefit/common/experience.hpp"
#include "wirefit/common/network.hpp"
#include "wirefit/common/parameters.hpp"
#include "wirefit/common/replay_buffer.hpp"
#include "wirefit/common/replay_transform.hpp"
#include "wirefit/common/snapshot.hpp"
#include "wirefit/common/status.hpp"
#include "wirefit/common/wire_fitter.hpp"

namespace wirefit {

class BatchTrainer;  // the modern learner's think kernel (common/src/batch_trainer.hpp)
struct BatchSample;

/// Running totals; nothing a user gives the learner is dropped without a count here.
struct LearnerCounters {
  std::uint64_t acts = 0;
  std::uint64_t explored_acts = 0;
  std::uint64_t experiences_stored = 0;
  std::array<std::uint64_t, status_count> rejected{};  ///< experiences refused, by Status
  std::uint64_t replays = 0;             ///< experiences trained on (Parts 2 and 3)
  std::uint64_t divergence_resets = 0;   ///< weight resets after detected divergence (§7.6.2)
  /// Experiences stored whose reward the transform saturates (|r| > reward_saturation_limit,
  /// with the transform on): the learner can hardly tell their rewards apart.
  std::uint64_t rewards_saturated = 0;
  /// Experiences stored, once an online scaling is fixed, with a state
  /// component beyond +-2 under the scaling in use when it arrived: a scaling
  /// that misses the states the plant reaches (SignalScaling).
  std::uint64_t inputs_outside = 0;
  /// ScalingMode::following: times the scaling was widened.
  std::uint64_t scaling_widened = 0;
  /// The last divergence reset's chosen value and the limit it was above
  /// (Learner::divergence_limit); NaN before any.
  double divergence_value = std::numeric_limits<double>::quiet_NaN();
  double divergence_limit = std::numeric_limits<double>::quiet_NaN();
  /// Algorithm::modern: minibatch updates done, and those skipped because a
  /// network's gradient was not finite (its weights then stay as they were).
  std::uint64_t updates = 0;
  std::uint64_t updates_skipped = 0;

  std::uint64_t rejected_total() const noexcept {
    std::uint64_t total = 0;
    for (auto n : rejected) total += n;
    return total;
  }
};

/// Eq 3.6: r = (1 - gamma) tanh(raw).
double transform_reward(double raw, double gamma) noexcept;

/// Beyond |raw| = 2 Eq 3.6 saturates: tanh(2) = 0.964, so every larger reward
/// maps into the last 3.6% of the range. A task whose rewards are mostly
/// larger needs them scaled down (docs/EMBEDDING.md, "Rewards and units").
inline constexpr double reward_saturation_limit = 2.0;
/// The fraction of stored experiences with saturated rewards above which
/// wirefit warns (after at least reward_saturation_sample of them).
inline constexpr double reward_saturation_warning = 0.1;
inline constexpr std::uint64_t reward_saturation_sample = 1000;
/// Whether `saturated` of `stored` experiences call for the warning.
constexpr bool rewards_mostly_saturated(std::uint64_t saturated, std::uint64_t stored) noexcept {
  return stored >= reward_saturation_sample &&
         static_cast<double>(saturated) > reward_saturation_warning * static_cast<double>(stored);
}

/// Eq 4.1 (advantage learning):
///   A_new = (1/k) [r + gamma max_i q_i(x_{t+1})] + (1 - 1/k) max_i q_i(x_t),
/// where the bracket is r alone for a terminal experience (Fig 3.8 step b).
/// k = 1 gives the one-step Q-learning target.
double advantage_target(double reward, bool terminal, double max_next, double max_current,
                        double gamma, double k) noexcept;

/// `parameters` for a learner that only acts or is analysed (drawing the
/// initial weights, loading a snapshot): a replay buffer of one experience,
/// so that its memory is the network's, whatever capacity was recorded.
LearnerParameters without_replay(LearnerParameters parameters) noexcept;

/// Bytes the modern learner's training state adds to the network (its
/// trainer, twin and batch copies; 0 for the thesis's learner), so that a
/// server can bound a session's memory from its HELLO.
std::size_t training_bytes(int state_size, int action_size, const LearnerParameters& parameters) noexcept;

/// True when `snapshot` has the shape (sizes, hidden units, wires) of a
/// learner with these sizes and parameters.
bool same_shape(const Snapshot& snapshot, int state_size, int action_size,
                const LearnerParameters& parameters) noexcept;

/// `parameters` with a fixed scaling's empty state vectors written out
/// (offsets 0, scales 1, `state_size` of each): the form a learner, a HELLO
/// and a snapshot record.
LearnerParameters with_state_vectors(LearnerParameters parameters, int state_size);

/// Put the weights of `snapshot` and the input scaling they were trained on
/// into `network`. False, with `network` unchanged, unless the snapshot's
/// weight count and scaling vectors fit it. Allocates nothing.
bool assign_weights(const Snapshot& snapshot, Network& network) noexcept;

/// The single-threaded learner. Configuration (construction, limits,
/// restore) may allocate and throw; act, learn and think do neither.
class Learner {
 public:
  /// Throws std::invalid_argument, naming the bad value, when sizes or parameters are invalid.
  Learner(int state_size, int action_size, const LearnerParameters& parameters = {},
          ReplayGrowth replay_growth = ReplayGrowth::eager);
  ~Learner();
  Learner(Learner&&) noexcept;
  Learner& operator=(Learner&&) noexcept;

  // ---- Part 1: acting (real-time safe) -----------------------------------
  /// Greedy action with exploration (Fig 3.7 c-e). Errors leave `action` unchanged.
  /// A detected divergence resets the weights here (bounded time, no allocation).
  Status act(std::span<const double> state, std::span<double> action,
             ActResult* result = nullptr) noexcept;
  /// Greedy action without exploration; does not feed the divergence monitor.
  Status greedy(std::span<const double> state, std::span<double> action,
                ActResult* result = nullptr) noexcept;

  // ---- Storing and learning ---------------------------------------------
  /// Step 1i: check and store an experience. Invalid or irrelevant experiences
  /// and any failing the sanity checks are refused, counted by reason, and
  /// change nothing else. Allocates nothing.
  Status learn(const ExperienceView& experience) noexcept;
  /// Parts 2 and 3 (Figs 3.8, 3.9) on `n` experiences drawn uniformly from the
  /// buffer. Returns how many were replayed (0 when the buffer is empty or an
  /// online scaling is still watching, `scaling_fixed()` false).
  int think(int n) noexcept;
  /// Parts 2 and 3 on one experience given directly (not stored). Checked as `learn`.
  Status train(const ExperienceView& experience) noexcept;
  /// With `parameters().train_newest`, train once on an experience just
  /// stored (Fig 3.8 step a, "the last experience recorded"); otherwise nothing.
  void train_newest(const ExperienceView& experience) noexcept;
  /// act-learn (Fig 5.2): `learn`, then (if stored) `train_newest` and
  /// `think(parameters().thinks)`.
  Status learn_and_think(const ExperienceView& experience) noexcept;
  /// learn architecture (Fig 5.1): learn from the previous transition, think,
  /// and return the next action for `experience.next_state` in `next_action`.
  /// The action is chosen even when the experience is refused.
  Status learn_act(const ExperienceView& experience, std::span<double> next_action,
                   ActResult* result = nullptr) noexcept;

  /// Rewrite every replayed experience with `transform` (phantom targets,
  /// mirroring; §2.4.1). Not owned: it must outlive its use; nullptr
  /// replays the stored experiences as they are.
  void set_replay_transform(const ReplayTransform* transform) noexcept { transform_ = transform; }

  // ---- Analysis ----------------------------------------------------------
  /// The wires for a state, in the wire layout (fitter().outputs() values).
  Status wires(std::span<const double> state, std::span<double> out) noexcept;
  /// Q(x, u) by Eq 3.1.
  Status q_value(std::span<const double> state, std::span<const double> action,
                 double* q) noexcept;
  /// How well the current weights predict: the root mean square of the
  /// advantage-learning error (Fig 3.8 step b's target with Eq 4.1's
  /// advantage, as the update computes it, less Q(x, u) of Eq 3.1) over the `newest`
  /// newest stored experiences, in the learner's (scaled) reward units.
  /// Lower is better; NaN when nothing is stored or online scaling still
  /// watches. Changes no weight and no counter.
  double recent_error(std::size_t newest) noexcept;
  /// The same error of one experience, stored or not, under the current
  /// weights: scored before the learner trains on it, an out-of-sample
  /// figure (ThinkOptions::score_fresh). NaN while online scaling watches.
  double error_of(const ExperienceView& experience) noexcept;

  /// Algorithm::modern: the return the update trains stored experience
  /// `index` (0 the oldest) on, its up to `n_step` rewards in the learner's
  /// units summed with gamma, and in `*discount` the factor of its bootstrap
  /// (gamma^m after m rewards; 0 when they reach a terminal experience). NaN
  /// for the thesis's learner or an index out of range.
  double n_step_return(std::size_t index, double* discount) const noexcept;

  // ---- Divergence and weights -------------------------------------------
  /// Fresh small random weights; the buffer is kept (§7.6.2). Counted, with
  /// the value that completed the divergent run and the limit it was above
  /// (LearnerCounters::divergence_value, divergence_limit).
  void reset_weights(double value = std::numeric_limits<double>::quiet_NaN(),
                     double limit = std::numeric_limits<double>::quiet_NaN()) noexcept;
  /// The chosen-action value above which an act counts as divergent
  /// (DivergenceParameters): the threshold, or, relative, the largest value
  /// the stored rewards allow plus `threshold` times the values' range, in
  /// the units the learner uses; +infinity before any reward is stored.
  double divergence_limit() const noexcept;
  /// Floating-point operations of one minibatch update of the modern learner
  /// (multiply-adds as two, the matrix products only); 0 for the thesis's.
  double flops_per_update() const noexcept;
  /// The network's weights were replaced from outside (ThinkEngine's
  /// non-finite guard): the modern learner's training networks follow them
  /// (its twin keeps its own weights when they are finite). Nothing for the thesis's learner.
  void weights_replaced() noexcept;
  /// Algorithm::modern: the second wire-fitted network's weights (clipped
  /// double Q), in the network's order; empty for the thesis's learner.
  std::span<const double> twin_weights() const noexcept { return twin_; }

  // ---- Snapshots ---------------------------------------------------------
  /// Weights, shape, parameters and counters.
  Snapshot snapshot() const;
  /// Load weights and counters from a snapshot of the same shape; wrong_shape
  /// otherwise (and nothing changes).
  SnapshotError restore(const Snapshot& snapshot) noexcept;
  /// Population-based training (a think server's, PROTOCOL.md §9): take a
  /// better learner's weights (and its reward scale and scaling state) and
  /// learn on at `alpha`, keeping this learner's replay buffer and counters.
  /// Nothing changes unless the snapshot is of this shape and alpha is in (0, 1].
  SnapshotError adopt(const Snapshot& snapshot, double alpha) noexcept;

  // ---- Signal scaling (SignalScaling) ------------------------------------
  /// False while an online scaling watches its first experiences; until then
  /// nothing is replayed or trained.
  bool scaling_fixed() const noexcept { return scaling_fixed_; }
  /// The reward scale in use (1 until an online scaling is fixed).
  double reward_scale() const noexcept { return reward_scale_; }

  // ---- Accessors ---------------------------------------------------------
  int state_size() const noexcept { return state_size_; }
  int action_size() const noexcept { return action_size_; }
  const LearnerParameters& parameters() const noexcept { return parameters_; }
  const WireFitter& fitter() const noexcept { return actor_.fitter(); }
  const Network& network() const noexcept { return network_; }
  Network& network() noexcept { return network_; }
  Actor& actor() noexcept { return actor_; }
  ReplayBuffer& replay() noexcept { return replay_; }
  const ReplayBuffer& replay() const noexcept { return replay_; }
  const LearnerCounters& counters() const noexcept { return counters_; }

 private:
  // The advantage-learning target of one experience (Fig 3.8 step b with Eq 4.1) under the current
  // weights; leaves the wires of `state` in the workspace (train_one, error_at).
  double target_of(const double* state, const double* next_state, double reward, bool terminal) noexcept;
  // The advantage-learning error of one experience (recent_error, error_of).
  double error_at(const double* state, const double* action, const double* next_state, double reward,
                  bool terminal) noexcept;
  Status check(const ExperienceView& experience) const noexcept;
  void train_experience(const ExperienceView& experience) noexcept;
  void train_one(const double* state, const double* action, const double* next_state,
                 double reward, bool terminal) noexcept;
  double max_value(const double* outputs) const noexcept;
  void watch_scaling(const ExperienceView& experience) noexcept;
  /// After the scaling is fixed: count an experience beyond it and, with
  /// ScalingMode::following, widen the scaling to take it.
  void check_scaling(const ExperienceView& experience) noexcept;
  // Algorithm::modern: a batch sample of stored experience `index` (its n-step return), one
  // update, and the acting network taken from the trainer.
  BatchSample modern_sample(std::size_t index) const noexcept;
  BatchSample modern_sample(const double* state, const double* action, const double* next_state,
                            double reward, bool terminal) const noexcept;
  void modern_update() noexcept;
  void train_batch() noexcept;           // batch_ through the trainer, counted
  void take_trained_weights() noexcept;  // the trainer's networks into network_ and twin_
  void draw_twin() noexcept;             // fresh twin weights, after network_'s draw
  void modern_load() noexcept;
  double learner_reward(double raw) const noexcept;

  int state_size_;
  int action_size_;
  LearnerParameters parameters_;
  Network network_;
  Actor actor_;
  ReplayBuffer replay_;
  Rng weight_rng_;
  Rng replay_rng_;
  NetworkWorkspace workspace_;
  std::vector<double> new_wires_;
  const ReplayTransform* transform_ = nullptr;
  std::vector<double> transformed_;  // state, action, next state of a transformed replay
  LearnerCounters counters_;
  // Algorithm::modern: the trainer, the twin's weights (double, for snapshots), a batch being
  // built, the replays owed to the next batch, and copies of transformed replays.
  std::unique_ptr<BatchTrainer> trainer_;
  std::vector<double> twin_;
  std::vector<BatchSample> batch_;
  std::vector<double> batch_copies_;
  int owed_ = 0;
  // SignalScaling: in use, and an online scaling's watch (largest |x_i| and |r| so far).
  bool scaling_fixed_ = true;
  double reward_scale_ = 1.0;
  std::uint64_t scaling_watched_ = 0;
  std::vector<double> state_extent_;
  double reward_extent_ = 0.0;
  std::vector<double> widened_scale_;  // ScalingMode::following: the scale being widened (no allocation)
  DivergenceMonitor divergence_;  // §7.6.2, against divergence_limit() at each act
};

}  // namespace wirefit
