// wirefit-sim's task options: each task's group (boat, cart-pole, the episodic tasks, track1d, the
// Nomad, HyDrA) and their conversion to the simulator's options.

#include "invocation.hpp"

namespace wirefit::sim {

void Invocation::declare_tasks(CLI::App& app) {
  auto* boat = app.add_option_group("boat");
  boat->add_option("--targets", o.boat.targets, "boat: targets per run")->check(CLI::Range(1, 100000));
  boat->add_option("--steps-per-target", o.boat.steps_per_target, "boat: steps per target")
      ->check(CLI::Range(1, 1000000));
  for (auto i : {BoatIntegration::explicit_euler, BoatIntegration::semi_implicit, BoatIntegration::world_momentum}) {
    integrations.emplace(boat_integration_name(i), i);
  }
  boat->add_option("--boat-integration", integration,
                   "boat: how Eq 3.7 is integrated: semi-implicit (velocities, then pose), explicit (pose "
                   "with the old velocities, then velocities) or world-momentum (semi-implicit, the hull's "
                   "momentum kept in the world frame while it turns)")
      ->check(CLI::IsMember(integrations))->capture_default_str();
  boat->add_option("--baseline-gain", o.boat_baseline_gain,
                   "boat: scale of the hand-coded controller's gains (also as --passive-steps teacher)")
      ->capture_default_str();
  boat->add_option("--baseline-thrust-limit", o.boat_baseline_limit,
                   "boat: bound of the hand-coded controller's forward and turning commands, in (0, 1]")
      ->capture_default_str();
  auto* cart = app.add_option_group("cartpole");
  cart->add_option("--attempts", o.cartpole.attempts, "cartpole: attempts per run")
      ->check(CLI::Range(1, 1000000))->capture_default_str();
  cart->add_option("--max-steps", o.cartpole.max_steps, "cartpole: steps that count as balanced")
      ->check(CLI::Range(1, 100000000))->capture_default_str();
  cart->add_option("--step-budget", o.cartpole.step_budget, "cartpole: steps per run in all")
      ->check(CLI::Range(1L, 1000000000L))->capture_default_str();
  cart->add_option("--track-length", o.cartpole.track_length, "cartpole: track length, m")
      ->capture_default_str();
  auto* pendulum = app.add_option_group("episodic tasks (pendulum, reacher, mountaincar, swingup)");
  pendulum->add_option("--train-steps", train_steps,
                       "episodic tasks: training steps (pendulum 20000 in episodes of 200, reacher 30000 of 100, mountaincar 49950 of at most 999, swingup 50000 of 500)")
      ->check(CLI::Range(200L, 100000000L));
  pendulum->add_option("--evaluation-episodes", evaluation_episodes,
                       "episodic tasks: greedy episodes after training, their mean return the score (default 10)")
      ->check(CLI::Range(1, 100000));
  pendulum->add_option("--control-hz", control_hz,
                       "episodic tasks, with --realtime: steps per second of wall-clock time (default: the plant's own rate)")
      ->check(CLI::Range(0.0, 1000.0));
  auto* track = app.add_option_group("track1d");
  track->add_option("--steps", o.track.steps, "track1d: steps per run")
      ->check(CLI::Range(1, 100000000))->capture_default_str();
  track->add_option("--block", o.track.block, "track1d: steps per reported block")
      ->check(CLI::Range(1, 100000000))->capture_default_str();
  track->add_option("--limit", o.track.limit,
                    "track1d: a safety system vetoes actions that would move the object beyond "
                    "+-LIMIT and holds it still (5.4); 0: no limit")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  auto* nomad = app.add_option_group("nomad");
  NomadOptions& np = o.nomad.plant;
  np.map.clear();  // the task's own map unless --map
  nomad->add_option("--map", np.map, "nomad: a built-in map (office, corridor, room) or a map file (docs/NOMAD.md); "
                                     "default office, room for nomad-servo");
  nomad->add_option("--camera-height", np.camera.height, "nomad: camera height, m")->capture_default_str();
  nomad->add_option("--camera-tilt", camera_tilt, "nomad: camera tilt below horizontal, degrees")->capture_default_str();
  nomad->add_option("--camera-yaw", camera_yaw, "nomad: camera yaw from the translation axis, degrees (left positive)")
      ->capture_default_str();
  nomad->add_flag("--misaligned-camera", misaligned,
                  "nomad: the camera of Fig 6.14, turned 30 degrees left and 0.15 m off the axis");
  nomad->add_option("--carpet-noise", np.carpet_noise, "nomad: noise of a raw carpet match")->capture_default_str();
  nomad->add_option("--lighting", np.lighting, "nomad: largest mismatch lighting adds to carpet")->capture_default_str();
  nomad->add_option("--carpet-alpha", np.alpha, "nomad: Eq 6.2 alpha (between frames)")->capture_default_str();
  nomad->add_option("--carpet-beta", np.beta, "nomad: Eq 6.2 beta (horizontal neighbours)")->capture_default_str();
  nomad->add_option("--track-noise", np.track_noise, "nomad: noise of a tracked image coordinate")->capture_default_str();
  nomad->add_option("--track-loss", np.track_loss, "nomad: chance per frame that tracking fails")->capture_default_str();
  nomad->add_option("--encoder-noise", np.encoder_noise, "nomad: noise of a measured velocity")->capture_default_str();
  nomad->add_option("--encoder-glitch", np.encoder_glitch,
                    "nomad: chance per action of a wild encoder reading (refused by the sanity limits, 6.7.1)")
      ->capture_default_str();
  nomad->add_option("--sensing-frames", np.sensing_frames, "nomad: image processing latency, frames (30 Hz)")
      ->capture_default_str();
  nomad->add_option("--actuation-frames", np.actuation_frames, "nomad: command latency, frames")->capture_default_str();
  nomad->add_option("--veto-action", veto_action,
                    "nomad: what the infra-red veto executes instead: stop (zero motion) or turn-away (no "
                    "translation, a turn away from the nearest obstacle the ring sees)")
      ->check(CLI::IsMember(veto_actions))->capture_default_str();
  nomad->add_flag("--smooth-against-next", np.smooth_against_next,
                  "nomad: the smooth-motion reward terms (Figs 6.8, 6.10) compare the command with the velocities "
                  "measured after it, not before");
  nomad->add_option("--servo-energy", np.servo_energy, "nomad: weight of -(T^2 + R^2) in the servo reward (Fig 6.10)")
      ->capture_default_str();
  nomad->add_option("--servo-smooth", np.servo_smooth, "nomad: weight of the smooth-motion term in the servo reward")
      ->capture_default_str();
  nomad->add_option("--wander-forward", np.wander_forward, "nomad: weight of +t in the wander reward (Fig 6.8)")
      ->capture_default_str();
  nomad->add_option("--wander-smooth", np.wander_smooth, "nomad: weight of the smooth-motion term in the wander reward")
      ->capture_default_str();
  nomad->add_option("--max-change", o.nomad_max_change,
                    "nomad: the client's acceleration filter, largest command change per action (5.4)")
      ->capture_default_str();
  nomad->add_option("--actions", o.nomad.actions, "nomad-wander, nomad-forage: actions in the trial")
      ->check(CLI::Range(1L, 100000000L))->capture_default_str();
  nomad->add_option("--experiences", o.nomad.experiences, "nomad-servo: steps of learning before the evaluation")
      ->check(CLI::Range(0L, 100000000L))->capture_default_str();
  nomad->add_option("--evaluations", o.nomad.evaluations, "nomad-servo: greedy acquisitions scored")
      ->check(CLI::Range(1, 100000))->capture_default_str();
  nomad->add_option("--tolerance", o.nomad.tolerance, "nomad: image units from the goal that count as reached")
      ->capture_default_str();
  nomad->add_option("--pursue-every", o.nomad.pursue_every,
                    "nomad-servo, nomad-forage: pursue one target in N; the others are tracked while wandering "
                    "drives (6.6)")
      ->check(CLI::Range(1, 100))->capture_default_str();
  nomad->add_flag("--no-behaviour-sharing", no_sharing,
                  "nomad: a behaviour learns only from the steps it drove (no learning from other behaviours, 6.6)");
  auto* hydra = app.add_option_group("hydra");
  hydra->add_option("--hydra-config", hydra_config,
                    "hydra: JOINTS/AXES included (Fig 7.8): joints pan, tilt, left-verge (lv), right-verge (rv); "
                    "axes left-x (lx), left-y (ly), right-x (rx), right-y (ry); 'all'; axes may be 'none'")
      ->capture_default_str();
  hydra->add_option("--target", hydra_target,
                    "hydra: the training targets: static (moved while covered), swing (pendulum), elastic, "
                    "apparatus (7.5.2), apparatus-static (its weight covered)")
      ->capture_default_str();
  hydra->add_option("--train-actions", o.hydra.train_actions, "hydra: actions of learning before the evaluations")
      ->check(CLI::Range(0L, 100000000L))->capture_default_str();
  hydra->add_option("--evaluate-seconds", o.hydra.evaluate_seconds,
                    "hydra: seconds of each evaluation (static targets, then the swinging target), learning off")
      ->capture_default_str();
  hydra->add_option("--camera-delay", o.hydra_camera_delay,
                    "hydra: actions by which the cameras lag the joint encoders")->capture_default_str();
  hydra->add_option("--parallax", o.hydra.plant.parallax, "hydra: m the optical centre sits ahead of the verge axis")
      ->capture_default_str();
  hydra->add_option("--tilt-mismatch", o.hydra.plant.tilt_mismatch,
                    "hydra: rad the right camera is tilted against the left")->capture_default_str();
  hydra->add_option("--pixel-noise", o.hydra.plant.pixel_noise, "hydra: tracking noise, pixels")->capture_default_str();
  hydra->add_option("--blur-speed", o.hydra.plant.blur_speed,
                    "hydra: image speed (px/s) beyond which the tracker loses the target")->capture_default_str();
  hydra->add_option("--smooth-weight", o.hydra.plant.smooth_weight,
                    "hydra: weight of -|joint velocity - command| (Fig 7.6)")->capture_default_str();
  hydra->add_option("--velocity-weight", o.hydra.plant.velocity_weight,
                    "hydra: weight of -|pixel velocity| (Fig 7.6)")->capture_default_str();
  hydra->add_option("--swing-amplitude", o.hydra.plant.swing_amplitude,
                    "hydra: rad the pendulum is swung to (between 0.55 and 1 times this)")->capture_default_str();
  hydra->add_option("--joint-speed", hydra_speed,
                    "hydra: rad/s of the tilt and verge joints at a command of 1 (pan: half of it)")
      ->check(CLI::PositiveNumber)->capture_default_str();
  hydra->add_option("--settle-pixels", o.hydra.settle_pixels, "hydra: |error| that counts as fixated, pixels")
      ->capture_default_str();
}

bool Invocation::finish_tasks() {
  if (const std::string e = HydraConfig::parse(hydra_config, o.hydra.plant.config); !e.empty()) return usage(e);
  if (!parse_hydra_target(hydra_target, o.hydra.train)) {
    return usage("--target '" + hydra_target + "': use static, swing, elastic, apparatus or apparatus-static");
  }
  NomadOptions& np = o.nomad.plant;
  o.hydra.plant.actuation_frames = np.actuation_frames;
  o.hydra.plant.max_velocity = {hydra_speed / 2, hydra_speed, hydra_speed, hydra_speed};
  if (misaligned) {
    np.camera = CameraMount::misaligned();
  } else {
    np.camera.yaw = camera_yaw * kRadiansPerDegree;
  }
  np.camera.tilt = camera_tilt * kRadiansPerDegree;
  o.nomad.share = !no_sharing;
  np.veto_action = veto_actions.at(veto_action);
  for (EpisodeProtocol* e : {static_cast<EpisodeProtocol*>(&o.pendulum), static_cast<EpisodeProtocol*>(&o.reacher),
                            static_cast<EpisodeProtocol*>(&o.mountaincar), static_cast<EpisodeProtocol*>(&o.swingup)}) {
    if (train_steps > 0) e->train_steps = train_steps;
    if (evaluation_episodes > 0) e->evaluation_episodes = evaluation_episodes;
    e->control_hz = control_hz;
  }
  o.boat.integration = integrations.at(integration);
  if (no_pending) o.delays.pending_commands_in_state = false;
  o.boat.score_to = o.boat.targets;
  o.boat.score_from = std::max(1, o.boat.targets - 4);
  return true;
}

}  // namespace wirefit::sim
