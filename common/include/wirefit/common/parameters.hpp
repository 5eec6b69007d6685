#pragma once
/// @file
/// Every tunable of the learner in one plain struct, with the thesis's
/// defaults (§4.4: k 0.2, gamma 0.8, alpha 0.25, hidden 10, wires 9,
/// thinks 200, c 0.01, approximate derivatives).

#include <cstdint>
#include <string>
#include <vector>

namespace wirefit {

/// How the wire fitter obtains dQ/dq and dQ/du (§4.4.8).
enum class DerivativeMode : std::uint8_t {
  approximate = 0,              ///< Eq 3.4 and 3.5 for every wire (inexact for the top wire)
  finite_difference_top = 1,    ///< central differences for the wire with the highest q, Eq 3.4/3.5 for the rest
  finite_difference_all = 2,    ///< central differences for every wire
};

/// Stable name of a derivative mode, as command lines and JSON spell it:
/// "approximate", "finite-difference-top" or "finite-difference".
const char* derivative_mode_name(DerivativeMode mode) noexcept;

/// Where the network's input and reward scaling comes from (docs/EMBEDDING.md, "Rewards and units").
enum class ScalingMode : std::uint8_t {
  none = 0,    ///< the raw state and reward (the thesis's procedure)
  fixed = 1,   ///< the user's SignalScaling::state_offset, state_scale and reward_scale
  online = 2,  ///< estimated from the first SignalScaling::experiences stored experiences
  /// online, and widened afterwards: a stored state component (or, for the
  /// modern learner without Eq 3.6, a reward) beyond what the scaling maps
  /// to +-1 (+-2) widens that scale to take it, and the weights are rescaled
  /// so that the function learned is unchanged (Learner::widen_scaling).
  following = 3,
};

/// Which learner trains the wires (docs/EMBEDDING.md, "Two learners"; docs/DESIGN.md).
enum class Algorithm : std::uint8_t {
  /// The thesis's (§3.2-§4.4): one hidden tanh layer, tanh wires, incremental
  /// backpropagation of each replay in double precision, Eq 3.2-3.5 and 4.1.
  thesis = 0,
  /// Wire fitting with TD3's machinery (Fujimoto et al. 2018; as in Q3C,
  /// Korkmaz et al. 2025): one or two hidden ReLU layers, tanh wire actions
  /// and linear wire values, the squared error of Eq 3.1's Q against a
  /// target from Polyak-averaged target networks (clipped double Q from two
  /// wire-fitted networks, target smoothing), minibatch Adam in single
  /// precision. The greedy action is still the highest wire's (§3.2).
  modern = 1,
};

/// What counts as a divergent value (DivergenceParameters).
enum class DivergenceMode : std::uint8_t {
  off = 0,
  /// §7.6.2: a chosen-action value above `threshold` (0.5 in the thesis,
  /// set for its reward transform on its plants, whose rewards are mostly
  /// negative).
  absolute = 1,
  /// In the units the learner uses: a chosen-action value above the
  /// largest value the stored rewards allow, r_max / (1 - gamma), by more
  /// than `threshold` times the values' range (r_max - r_min) / (1 - gamma),
  /// with r the rewards as the learner sees them (scaled, and transformed
  /// by Eq 3.6 when it is on) and 0 always within [r_min, r_max] (a fresh
  /// network's values). On a plant of negative rewards under Eq 3.6
  /// (r_max 0, a range of about 1) a threshold of 0.5 is the thesis's
  /// rule; on a plant of positive rewards legitimate values near r_max /
  /// (1 - gamma) no longer count.
  relative = 2,
};

/// Stable names as command lines and JSON spell them.
const char* mode_name(DerivativeMode mode) noexcept;
const char* mode_name(ScalingMode mode) noexcept;
const char* mode_name(Algorithm algorithm) noexcept;
const char* mode_name(DivergenceMode mode) noexcept;
/// Values of each mode enum (its record byte is below this).
constexpr std::uint8_t mode_count(DerivativeMode) noexcept { return 3; }
constexpr std::uint8_t mode_count(ScalingMode) noexcept { return 4; }
constexpr std::uint8_t mode_count(Algorithm) noexcept { return 2; }
constexpr std::uint8_t mode_count(DivergenceMode) noexcept { return 3; }

/// What the network sees: component i of a state enters the network as
/// (x_i - offset_i) * scale_i, and a reward enters Eq 3.6 as
/// r * reward_scale. The transform (1 - gamma) tanh(r) saturates beyond
/// |r| = 2, and tanh hidden units beyond inputs of a few units, so signals
/// that are far larger than 1 look all alike to the learner.
///
/// `online` watches the first `experiences` stored experiences, then fixes
/// offset 0 and scale 1 / max |x_i| for every state component (over both
/// states of each experience; 1 for a component that was always 0), so the
/// states seen fit in [-1, 1], and reward_scale 2 / max |r| (1 for rewards
/// always 0), so the rewards seen fit in [-2, 2], where Eq 3.6 does not yet
/// saturate (docs/RESULTS.md measures both targets). Until then the learner stores but does not
/// replay; the replays owed are done when the scaling is fixed. With `online`
/// the scaling never changes after that; `following` widens it whenever a
/// stored experience goes beyond it (states beyond +-1, rewards beyond +-2),
/// rescaling the input layer's weights (and the wire values', for a reward)
/// so that the network computes the same function of the raw signals.
/// Snapshots carry the scaling in use (proto/SNAPSHOT.md), so acting,
/// analysis and every server see the same network inputs. Either way the
/// learner counts the stored experiences with a scaled state component
/// beyond +-2 (LearnerCounters::inputs_outside).
struct SignalScaling {
  ScalingMode mode = ScalingMode::none;
  /// online: experiences watched before the scaling is fixed (at least 1)
  std::uint32_t experiences = 1000;
  /// fixed: per state component; empty means offsets 0 and scales 1
  std::vector<double> state_offset, state_scale;
  double reward_scale = 1.0;  ///< fixed: a positive factor
  /// Estimated from the first `experiences` (online, and following).
  bool estimated() const noexcept { return mode == ScalingMode::online || mode == ScalingMode::following; }
  bool operator==(const SignalScaling&) const = default;
};

/// How exploration perturbs the greedy action in `act`.
enum class ExplorationKind : std::uint8_t {
  none = 0,
  uniform = 1,     ///< with probability p, a uniformly random action instead of the greedy one (§3.4)
  gaussian = 2,    ///< greedy action plus N(0, sigma^2) noise per component (§6.4.1)
  sinusoidal = 3,  ///< greedy action plus smoothly varying sinusoids of random amplitude and frequency (§6.7.1)
  /// greedy action plus temporally correlated Gaussian noise (an
  /// Ornstein-Uhlenbeck process sampled once per act): n <- rho n +
  /// sigma sqrt(1 - rho^2) N(0, 1), rho = exp(-1 / correlation_acts), so
  /// each component's noise has standard deviation sigma and forgets itself
  /// over about `correlation_acts` acts. Pushes held that long find what
  /// independent noise of the same size cannot (a sparse goal behind a hill).
  correlated = 4,
};

/// Exploration settings. Amplitudes are in the learner's action units ([-1, 1]).
struct ExplorationParameters {
  ExplorationKind kind = ExplorationKind::uniform;
  double probability = 0.1;        ///< uniform: chance of a random action per act (§3.4: 10%)
  double sigma = 0.1;              ///< gaussian and correlated: standard deviation
  double correlation_acts = 50.0;  ///< correlated: acts over which the noise forgets itself
  /// gaussian and correlated: 0 keeps sigma; otherwise the standard deviation
  /// after t exploring acts is sigma_final + (sigma - sigma_final) exp(-t / decay_acts).
  double decay_acts = 0.0;
  double sigma_final = 0.1;
  double amplitude = 0.3;          ///< sinusoidal: largest amplitude
  double min_period = 10.0;        ///< sinusoidal: shortest period, in acts
  double max_period = 100.0;       ///< sinusoidal: longest period, in acts
  double retune_probability = 0.02;///< sinusoidal: chance per act of drawing a new amplitude and frequency
  bool operator==(const ExplorationParameters&) const = default;
};

/// Divergence detection (§7.6.2): sustained chosen-action values above a
/// threshold mean the network diverged; the weights are reset, the
/// experiences kept.
struct DivergenceParameters {
  DivergenceMode mode = DivergenceMode::absolute;
  double threshold = 0.5;   ///< absolute: the value; relative: the fraction of the values' range (DivergenceMode)
  int window = 30;          ///< consecutive suspicious acts that declare divergence
  bool enabled() const noexcept { return mode != DivergenceMode::off; }
  bool operator==(const DivergenceParameters&) const = default;
};

/// The modern learner's own parameters (Algorithm::modern; the thesis's
/// learner ignores them). Each is an option that docs/RESULTS.md ablates.
struct ModernParameters {
  int hidden2 = 64;             ///< units of a second hidden ReLU layer; 0: one hidden layer
  int batch = 64;               ///< experiences per minibatch update (`thinks` counts experiences)
  double learning_rate = 1e-3;  ///< Adam's step size (beta 0.9, 0.999; epsilon 1e-8)
  double tau = 0.005;           ///< Polyak averaging of the target networks per update; 1: copy
  bool twin = true;             ///< clipped double Q: two networks, the smaller target
  double target_noise = 0.2;    ///< target smoothing: sigma of the noise on the next action; 0: none
  double target_noise_clip = 0.5;  ///< that noise clipped to +-this
  double gradient_clip = 10.0;  ///< largest gradient norm per network and update; 0: no clipping
  /// Control-point diversity: weight of the mean inverse distance between
  /// the wires' actions (Q3C's repulsion), added to each network's loss.
  double diversity = 0.0;
  /// Relevance filtering: Eq 3.1 over only the `relevance` wires nearest
  /// the action (largest 1 / d_i); 0 uses every wire.
  int relevance = 0;
  /// Smoothing relative to the wires' value range: c (max q - q_i) / (max q - min q)
  /// in d_i, so that c means the same whatever the values' scale (Q3C).
  bool relative_smoothing = true;
  /// n-step returns: the target sums up to n rewards of consecutive stored
  /// experiences (one continues another when its state is the other's next
  /// state) before bootstrapping with gamma^n.
  int n_step = 1;
  /// Action-conditioned values (Q3C): each wire's value from a critic
  /// network of the same hidden sizes given the state and that wire's action,
  /// instead of an output beside the action (NetworkShape::conditioned).
  bool conditioned = false;
  /// Wire ascent (with `conditioned`): each wire's action also climbs the
  /// critic's value at it, the loss -ascent times the mean of those values
  /// (TD3's actor objective, once per wire), while the critic learns from
  /// Eq 3.1's error alone. 0: none.
  double ascent = 0.0;
  /// Stored-action values (with `conditioned`): the critic also learns the
  /// value of each stored action itself, the loss `stored_values` times
  /// (critic(x, a) - target)^2 beside Eq 3.1's error at the wires (TD3's
  /// critic loss). 0: the critic learns only through the wires.
  double stored_values = 0.0;
  /// Critic targets (with `conditioned`): the next state's value is the
  /// target critics' at the smoothed next action, min over the twins (TD3's
  /// target), instead of the target networks' wire fit there (Q3C's).
  bool critic_target = false;
  bool operator==(const ModernParameters&) const = default;
};

/// The learner's parameters. `validate` says what is wrong, if anything.
struct LearnerParameters {
  /// Which learner: the thesis's (the default, every figure of the thesis) or the modern one.
  Algorithm algorithm = Algorithm::thesis;
  ModernParameters modern;
  // Method (§4.4 defaults).
  double advantage_k = 0.2;   ///< k of Eq 4.1; 1 gives one-step Q-learning
  double gamma = 0.8;         ///< discount factor
  double alpha = 0.25;        ///< global learning rate; each layer uses alpha / sqrt(fan-in) (§4.4.3)
  int hidden = 10;            ///< hidden tanh units
  int wires = 9;              ///< wires (action, value pairs)
  int thinks = 200;           ///< experience replays per action
  double smoothing = 0.01;    ///< c of Eq 3.1
  double epsilon = 1e-4;      ///< epsilon of Eq 3.1 (Appendix B)
  bool reward_transform = true;  ///< r = (1 - gamma) tanh(raw) (Eq 3.6)
  DerivativeMode derivatives = DerivativeMode::approximate;
  double init_scale = 0.5;    ///< initial weights uniform in +-init_scale / sqrt(fan-in)
  /// Bounded targets: every component of the moved wires of Eq 3.2/3.3
  /// (actions and values) is clamped to [-wire_bound, wire_bound] before
  /// backpropagation. A tanh output cannot reach +-1, and a target at or
  /// beyond it drives the unit into saturation, where its slope 1 - y^2
  /// vanishes and it can no longer learn to turn back; at 0.9 every output
  /// keeps a slope of at least 0.19 at its target. The learned actions then
  /// stay within about +-0.9 (exploration still reaches +-1). 0 leaves the
  /// targets unbounded; otherwise in (0, 1]. docs/RESULTS.md measures it.
  double wire_bound = 0.9;
  /// Fig 3.8 step a allows "the last experience recorded" besides replays:
  /// train on each new experience once when it is stored, on top of the
  /// `thinks` replays.
  bool train_newest = false;
  /// Count the bias in the fan-in of the per-layer rate alpha/sqrt(fan-in)
  /// (§4.4.3): sqrt(inputs + 1) and sqrt(hidden + 1) instead of sqrt(inputs)
  /// and sqrt(hidden).
  bool rate_counts_bias = false;
  bool fast_tanh = true;      ///< rational tanh approximation (§5.5); max abs error below 1e-7

  // Data management.
  std::uint32_t replay_capacity = 100000;  ///< experiences kept; the oldest are overwritten (counted)

  ExplorationParameters exploration;
  DivergenceParameters divergence;
  /// Network input and reward scaling; the state vectors of a fixed scaling
  /// are checked against the state size by the learner.
  SignalScaling scaling;

  std::uint64_t seed = 1;     ///< seeds weights, exploration and replay sampling

  /// Empty when every field is in range; otherwise a message naming the first bad field.
  std::string validate() const;
  bool operator==(const LearnerParameters&) const = default;
};

/// The parameter record: every parameter a learner's twin needs (all but
/// exploration, which acts only where the robot is, and the seed and a fixed
/// scaling's state vectors, which HELLO and a snapshot carry beside it), with
/// its JSON name, in wire order. HELLO's
/// parameter block (proto/PROTOCOL.md §4), a snapshot's (proto/SNAPSHOT.md),
/// wirefit-sim's summary and wirefit-inspect all encode from this one list:
/// `f(name, field...)` is called once per parameter with that field of each of
/// `p...` (one object to read or write it, two to copy or compare).
template <class F, class... P>
constexpr void for_each_recorded_parameter(F&& f, P&... p) {
  f("hidden", p.hidden...);
  f("wires", p.wires...);
  f("k", p.advantage_k...);
  f("gamma", p.gamma...);
  f("alpha", p.alpha...);
  f("smoothing", p.smoothing...);
  f("epsilon", p.epsilon...);
  f("init_scale", p.init_scale...);
  f("thinks", p.thinks...);
  f("replay_capacity", p.replay_capacity...);
  f("reward_transform", p.reward_transform...);
  f("derivatives", p.derivatives...);
  f("fast_tanh", p.fast_tanh...);
  f("divergence_reset", p.divergence.mode...);  // the byte of the earlier flag: 0 off, 1 absolute
  f("divergence_threshold", p.divergence.threshold...);
  f("divergence_window", p.divergence.window...);
  f("wire_bound", p.wire_bound...);
  f("train_newest", p.train_newest...);
  f("rate_counts_bias", p.rate_counts_bias...);
  f("scaling", p.scaling.mode...);
  f("scaling_experiences", p.scaling.experiences...);
  f("reward_scale", p.scaling.reward_scale...);
  f("algorithm", p.algorithm...);
  f("hidden2", p.modern.hidden2...);
  f("batch", p.modern.batch...);
  f("learning_rate", p.modern.learning_rate...);
  f("tau", p.modern.tau...);
  f("twin", p.modern.twin...);
  f("target_noise", p.modern.target_noise...);
  f("target_noise_clip", p.modern.target_noise_clip...);
  f("gradient_clip", p.modern.gradient_clip...);
  f("diversity", p.modern.diversity...);
  f("relevance", p.modern.relevance...);
  f("relative_smoothing", p.modern.relative_smoothing...);
  f("n_step", p.modern.n_step...);
  f("conditioned", p.modern.conditioned...);
  f("ascent", p.modern.ascent...);
  f("stored_values", p.modern.stored_values...);
  f("critic_target", p.modern.critic_target...);
}

/// The modern learner's defaults (Algorithm::modern; docs/EMBEDDING.md, "Two
/// learners"; docs/RESULTS.md measures each): two hidden layers of 64 ReLU
/// units, 9 wires, minibatches of 64 with one update per experience
/// (`thinks` 64), gamma 0.99 and k 1 (Q-learning), the raw reward (no
/// Eq 3.6) after a following online scaling (ScalingMode::following, which
/// keeps every scaled reward within +-2), relative smoothing c 0.1,
/// action-conditioned values (Q3C's critic) with a diversity of 1 and a wire
/// ascent of 1, temporally correlated exploration (sigma 0.5 over 50 acts),
/// and a relative divergence watch at 2 (the values' range twice over above
/// the best the stored rewards allow).
LearnerParameters modern_parameters();

/// The recorded part of `p` (its record, a fixed scaling's state vectors and
/// the seed) over default exploration: what a HELLO or a snapshot of a
/// learner with `p` gives back.
LearnerParameters recorded_parameters(const LearnerParameters& p);

}  // namespace wirefit
