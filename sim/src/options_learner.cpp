// wirefit-sim's learner options: the algorithm, the thesis's parameters (§4.4), the modern
// learner's, exploration, divergence (§7.6.2), scaling and the wire fitter's derivatives (§4.4.8).

#include "invocation.hpp"

namespace wirefit::sim {

void Invocation::declare_learner(CLI::App& app) {
  app.add_option("--algorithm", algorithm,
                 "the learner: thesis (incremental backpropagation, 3.2-4.4) or modern (wire fitting with TD3's "
                 "target networks, clipped double Q, target smoothing and minibatch Adam; docs/EMBEDDING.md, Two learners)")
      ->check(CLI::IsMember(algorithms))->capture_default_str();
  auto* modern = app.add_option_group("modern learner");
  modern->add_option("--hidden2", p.modern.hidden2, "modern: units of the second hidden layer (0: one layer)")
      ->capture_default_str();
  modern->add_option("--batch", p.modern.batch, "modern: experiences per minibatch update")->capture_default_str();
  modern->add_option("--learning-rate", p.modern.learning_rate, "modern: Adam's step size")->capture_default_str();
  modern->add_option("--tau", p.modern.tau, "modern: Polyak averaging of the target networks")
      ->capture_default_str();
  modern->add_flag("--no-twin", no_twin, "modern: one network, no clipped double Q");
  modern->add_option("--target-noise", p.modern.target_noise, "modern: target smoothing's sigma (0: none)")
      ->capture_default_str();
  modern->add_option("--target-noise-clip", p.modern.target_noise_clip, "modern: target smoothing's clip")
      ->capture_default_str();
  modern->add_option("--gradient-clip", p.modern.gradient_clip, "modern: largest gradient norm (0: none)")
      ->capture_default_str();
  modern->add_option("--diversity", p.modern.diversity, "modern: weight of the wires' repulsion term")
      ->capture_default_str();
  modern->add_option("--relevance", p.modern.relevance, "modern: wires nearest the action in Eq 3.1 (0: all)")
      ->capture_default_str();
  modern->add_flag("--conditioned", p.modern.conditioned,
                   "modern: each wire's value from a critic given the state and that wire's action (Q3C)");
  modern->add_option("--ascent", p.modern.ascent, "modern, conditioned: weight of each wire's climb up the critic")
      ->capture_default_str();
  modern->add_option("--stored-values", p.modern.stored_values,
                     "modern, conditioned: weight of the critic's own error at each stored action (TD3's critic loss; 0: none)")
      ->capture_default_str();
  modern->add_flag("--critic-target", p.modern.critic_target,
                   "modern, conditioned: the next value is the target critics' at the smoothed next action (TD3's), "
                   "not their wire fit there (Q3C's); --critic-target=false turns it off");
  modern->add_flag("--absolute-smoothing", absolute_smoothing,
                   "modern: c (max q - q_i) as Eq 3.1, not relative to the values' range");
  modern->add_option("--n-step", p.modern.n_step, "modern: rewards summed per target (n-step returns)")
      ->capture_default_str();
  app.add_option("--k", p.advantage_k, "advantage learning factor k (Eq 4.1)")->capture_default_str();
  app.add_option("--gamma", p.gamma, "discount factor")->capture_default_str();
  app.add_option("--alpha", p.alpha, "learning rate (per layer alpha/sqrt(fan-in))")->capture_default_str();
  app.add_option("--hidden", p.hidden, "hidden neurons")->capture_default_str();
  app.add_option("--wires", p.wires, "wires")->capture_default_str();
  app.add_option("--thinks", p.thinks, "experience replays per action")->capture_default_str();
  app.add_option("--smoothing", p.smoothing, "smoothing factor c (Eq 3.1)")->capture_default_str();
  app.add_option("--exploration", exploration, "uniform exploration: probability of a uniformly random action")
      ->capture_default_str();
  app.add_option("--exploration-kind", exploration_kind,
                 "uniform (3.4), gaussian (noise on the greedy action, 6.4.1), sinusoidal (6.7.1), correlated "
                 "(Ornstein-Uhlenbeck noise on the greedy action, for sparse goals) or none; "
                 "default: gaussian for the Nomad tasks, uniform for the others")
      ->check(CLI::IsMember(exploration_kinds));
  app.add_option("--exploration-sigma", p.exploration.sigma, "gaussian and correlated exploration: standard deviation")
      ->capture_default_str();
  app.add_option("--correlation-acts", p.exploration.correlation_acts,
                 "correlated exploration: acts over which the noise forgets itself")->capture_default_str();
  app.add_option("--exploration-decay", p.exploration.decay_acts,
                 "gaussian and correlated exploration: acts over which sigma decays to --exploration-sigma-final "
                 "(0: no decay)")->capture_default_str();
  app.add_option("--exploration-sigma-final", p.exploration.sigma_final,
                 "gaussian and correlated exploration: the standard deviation sigma decays to")->capture_default_str();
  app.add_option("--divergence-threshold", p.divergence.threshold,
                 "absolute: the chosen-action value that counts as divergent (7.6.2); relative: that fraction of the values' range above the best they allow")->capture_default_str();
  app.add_option("--divergence-window", p.divergence.window,
                 "consecutive divergent acts that reset the weights")->capture_default_str();
  app.add_flag("--no-divergence-reset", no_divergence, "never reset diverged weights");
  app.add_option("--divergence-mode", divergence_mode,
                 "absolute (7.6.2: a chosen value above the threshold) or relative (above the best value the "
                 "stored rewards allow by threshold times the values' range, in the learner's units); "
                 "default: the --defaults' (thesis: absolute 0.5, client: relative 2)")
      ->check(CLI::IsMember(divergence_modes));
  for (auto m : {ScalingMode::none, ScalingMode::fixed, ScalingMode::online, ScalingMode::following}) scaling_modes.emplace(mode_name(m), m);
  app.add_option("--scaling", scaling,
                 "network input and reward scaling (docs/EMBEDDING.md, Rewards and units): none (the thesis's raw signals), "
                 "fixed (--state-offset, --state-scale, --reward-scale), online (1 / max |x| and 2 / max |r| "
                 "over the first --scaling-experiences) or following (online, then widened whenever a state or "
                 "reward goes beyond it, the weights rescaled so that what they compute is unchanged)")
      ->check(CLI::IsMember(scaling_modes))->capture_default_str();
  app.add_option("--scaling-experiences", p.scaling.experiences, "online scaling: experiences watched")
      ->check(CLI::Range(1U, 100000000U))->capture_default_str();
  app.add_option("--reward-scale", p.scaling.reward_scale, "fixed scaling: the reward's factor")
      ->capture_default_str();
  app.add_option("--state-offset", p.scaling.state_offset, "fixed scaling: per state component, subtracted")
      ->delimiter(',');
  app.add_option("--state-scale", p.scaling.state_scale, "fixed scaling: per state component, the factor after")
      ->delimiter(',');
  app.add_flag("--no-reward-transform", raw_reward,
               "learn from the raw reward instead of (1 - gamma) tanh(reward) (Eq 3.6)");
  for (auto m : {DerivativeMode::approximate, DerivativeMode::finite_difference_top,
                 DerivativeMode::finite_difference_all}) {
    derivative_modes.emplace(derivative_mode_name(m), m);
  }
  app.add_option("--derivatives", derivatives,
                 "wire-fitter derivatives (4.4.8): approximate (Eq 3.4, 3.5), finite-difference-top "
                 "(central differences for the top wire), finite-difference (for every wire)")
      ->check(CLI::IsMember(derivative_modes))->capture_default_str();
  app.add_option("--replay-capacity", p.replay_capacity,
                 "experiences the replay buffer keeps; the oldest are overwritten")
      ->check(CLI::Range(1U, 100000000U))->capture_default_str();
  app.add_option("--init-scale", p.init_scale, "initial weights uniform in +-scale/sqrt(fan-in)")
      ->capture_default_str();
  app.add_option("--wire-bound", p.wire_bound,
                 "bounded targets: clamp the moved wires (Eq 3.2, 3.3) to +-BOUND before backpropagation; "
                 "0: unbounded")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_flag("--train-newest", p.train_newest,
               "also train once on each new experience when it is stored (Fig 3.8 step a)");
  app.add_flag("--rate-counts-bias", p.rate_counts_bias,
               "count the bias in the fan-in of the rate alpha/sqrt(fan-in) (4.4.3)");
  app.add_option("--phantom", o.phantom,
                 "boat: probability that a replay learns from a phantom target (1: only phantoms, 3.4.2)")
      ->capture_default_str();
  app.add_option("--mirror", o.mirror, "probability that a replay is mirrored (2.4.1)")
      ->capture_default_str();
  app.add_option("--passive-steps", o.passive_steps,
                 "the hand-coded controller drives this many steps while the learner learns (2.4.2)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--sensing-delay", o.delays.sensing,
                 "steps by which the learner's (and every controller's) sensing lags the plant")
      ->check(CLI::Range(0, Delays::kMax))->capture_default_str();
  app.add_option("--actuation-delay", o.delays.actuation,
                 "steps by which a command lags before it reaches the plant")
      ->check(CLI::Range(0, Delays::kMax))->capture_default_str();
  app.add_flag("--veto-learns-executed-only", veto_executed_only,
               "learn only the executed action of a vetoed step (Eq 5.1), not also the proposed one (Eq 5.4)");
  app.add_flag("--no-pending-commands", no_pending,
               "with delays: leave the commands still in the pipelines out of the state");
}

bool Invocation::finish_learner() {
  p.exploration.probability = exploration;
  p.algorithm = algorithms.at(algorithm);
  if (no_twin) p.modern.twin = false;
  if (absolute_smoothing) p.modern.relative_smoothing = false;
  // The modern learner's defaults choose their exploration (Gaussian); the
  // thesis's learner takes the task's.
  defaults_explore = defaults == "client" && p.algorithm == Algorithm::modern;
  if (!exploration_kind.empty()) p.exploration.kind = exploration_kinds.at(exploration_kind);
  else if (!defaults_explore) p.exploration.kind = spec->learner_setup(o, 0).exploration;
  if (!divergence_mode.empty()) p.divergence.mode = divergence_modes.at(divergence_mode);
  if (no_divergence) p.divergence.mode = DivergenceMode::off;
  if (raw_reward) p.reward_transform = false;
  p.scaling.mode = scaling_modes.at(scaling);
  p.derivatives = derivative_modes.at(derivatives);
  return true;
}

}  // namespace wirefit::sim
