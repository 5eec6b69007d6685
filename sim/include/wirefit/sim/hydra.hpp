#pragma once
/// @file
/// The simulated HyDrA binocular active head (thesis Chapter 7): pan, tilt,
/// left and right verge-axis joints in the Helmholtz (common elevation)
/// arrangement, driven by velocity commands; two narrow-field cameras whose
/// target tracking gives the learner pixel errors and pixel velocities; and
/// the targets of §7.5 and §7.6 (static targets moved while covered, a
/// swinging pendulum, elastic three-dimensional motion, the training
/// apparatus of §7.5.2). Any combination of joints and image axes is a task
/// (Fig 7.6, Fig 7.8). Frames come at 30 Hz and actions at 15 Hz.
/// docs/HYDRA.md documents every constant and choice.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "wirefit/common/random.hpp"
#include "wirefit/sim/delayed_plant.hpp"
#include "wirefit/sim/plant.hpp"
#include "wirefit/sim/protocol.hpp"

namespace wirefit::sim {

/// HyDrA's joints and image axes, in state order.
enum class HydraJoint { pan = 0, tilt = 1, left_verge = 2, right_verge = 3 };
enum class HydraAxis { left_x = 0, left_y = 1, right_x = 2, right_y = 3 };

/// Which joints and image axes a task includes (Fig 7.8).
struct HydraConfig {
  std::array<bool, 4> joints{false, false, false, true};  ///< pan, tilt, left verge, right verge
  std::array<bool, 4> axes{false, false, true, false};    ///< left x, left y, right x, right y
  int joint_count() const noexcept;
  int axis_count() const noexcept;
  /// Fig 7.6: 2 per joint (angle, velocity) and 2 per image axis (error, velocity).
  int state_size() const noexcept { return 2 * (joint_count() + axis_count()); }
  int action_size() const noexcept { return joint_count(); }
  /// Whether camera 0 (left) or 1 (right) has an included axis.
  bool uses_camera(int camera) const noexcept { return axes[2 * camera] || axes[2 * camera + 1]; }
  /// "JOINTS/AXES", e.g. "right-verge/right-x" or "pan,tilt,left-verge,right-verge/left-x,left-y,right-x,right-y".
  std::string name() const;
  /// Parse "JOINTS/AXES": comma-separated joints (pan, tilt, left-verge or lv,
  /// right-verge or rv; "all") and axes (left-x or lx, left-y or ly, right-x
  /// or rx, right-y or ry; "all"; "none"). At least one joint. Returns what
  /// is wrong, or "".
  static std::string parse(const std::string& text, HydraConfig& out);
};

/// What the target does.
enum class HydraTarget {
  static_steps,  ///< still, then covered, moved and revealed every few seconds (7.5.1)
  swing,         ///< a pendulum across the view: l 1.6 m, 0.64 m from the cameras at rest (7.5.5)
  elastic,       ///< a weight on elastic: three-dimensional, springy (7.6)
  apparatus,     ///< the training apparatus (7.5.2): the swinging weight, static targets, the cylinder
  apparatus_static,  ///< the apparatus with the weight covered: only the static targets switch
};
const char* hydra_target_name(HydraTarget t) noexcept;
bool parse_hydra_target(const std::string& text, HydraTarget& out) noexcept;

struct HydraOptions {
  HydraConfig config;
  HydraTarget target = HydraTarget::static_steps;
  // Mechanism (7.3).
  double baseline = 0.2;                         ///< m between the cameras' verge axes
  /// rad/s at a command of 1: 43 degrees/s, above the swinging target's fastest (about 38 degrees/s;
  /// Fig 7.15's joint actions reach about 30). Pan is slower (7.3).
  std::array<double, 4> max_velocity{0.375, 0.75, 0.75, 0.75};
  std::array<double, 4> max_acceleration{4.0, 12.0, 12.0, 12.0}; ///< rad/s^2 the joints can follow
  std::array<double, 4> limit{0.8, 0.5, 0.5, 0.5};               ///< rad either side of centre
  double limit_margin = 0.1;                      ///< rad: within this of a limit the joint slows
  double rest_verge = 0.05;                       ///< rad each camera is verged inward at start ("slightly verged")
  // Imperfections (7.6).
  double parallax = 0.0;                          ///< m the optical centre sits ahead of the verge axis
  double tilt_mismatch = 0.0;                     ///< rad the right camera is tilted against the left
  // Cameras and tracking.
  double hfov = 0.35;                             ///< rad (20 degrees: narrow field)
  int width = 320, height = 240;                  ///< pixels
  double pixel_noise = 0.5;                       ///< standard deviation of a tracked position, pixels
  double blur_speed = 700.0;                      ///< px/s of image motion beyond which tracking fails (7.5.4)
  double swing_amplitude = 0.11;                  ///< rad: the pendulum is swung to between 0.55 and 1 times this
  // Timing.
  double frame_period = 1.0 / 30.0;
  int frames_per_action = 2;                      ///< 15 Hz actions
  int actuation_frames = 1;                       ///< command latency, frames
  /// Seconds between actions.
  double control_period() const noexcept { return frame_period * frames_per_action; }
  // Reward weights (Fig 7.6: absolute values).
  double smooth_weight = 0.2;                     ///< -|joint velocity - command|, per joint
  double velocity_weight = 0.1;                   ///< -|pixel velocity|, per axis
  // State scaling.
  double velocity_scale = 1000.0;                 ///< px/s that count as 1 in the state
  std::string validate() const;
};

/// The target's truth: a point in the head's frame (x forward, y left, z up, metres).
struct HydraScene {
  std::array<double, 3> position{0.64, 0.0, 0.0};
  bool covered = false;
};

/// The simulated head as a task with one behaviour.
class HydraPlant final : public Task {
 public:
  /// Throws std::invalid_argument for bad options.
  explicit HydraPlant(const HydraOptions& options);

  std::string_view name() const noexcept override { return "hydra"; }
  int state_size() const noexcept override { return options_.config.state_size(); }
  int action_size() const noexcept override { return options_.config.action_size(); }
  double control_period() const noexcept override { return options_.control_period(); }
  void reset(std::uint64_t seed) override;
  std::span<const double> state() const noexcept override { return state_; }
  /// Invalid while the target is not tracked in every camera with an included axis (§5.1).
  bool state_valid() const noexcept override { return tracked_; }
  StepResult step(std::span<const double> action) override;

  const HydraOptions& options() const noexcept { return options_; }
  /// Joint angles (rad) and actual velocities (rad/s), pan, tilt, left, right.
  const std::array<double, 4>& joints() const noexcept { return angle_; }
  const std::array<double, 4>& joint_velocities() const noexcept { return velocity_; }
  /// The last command per joint (all four; excluded joints stay at 0), in command units.
  const std::array<double, 4>& commands() const noexcept { return command_; }
  /// The target's image point in camera c (pixels from the centre, x right, y down); nullopt behind.
  std::optional<std::array<double, 2>> image(int camera) const noexcept;
  /// The true target position now.
  const HydraScene& scene() const noexcept { return scene_; }
  /// The pendulum's angle (swing and apparatus), rad.
  double pendulum_angle() const noexcept { return phi_; }
  /// The head-frame direction of the target from the right camera's verge axis, rad (left positive).
  double target_bearing(int camera) const noexcept;
  /// The experimenter moves the target back into the camera's view (7.5.1:
  /// "The target must then be moved back into the camera's view for further
  /// learning to occur"); counted.
  void bring_into_view();
  /// Whether the target is inside the frame of every camera with an included axis (covered or not).
  bool target_in_view() const noexcept { return in_view(scene_.position, 1.0); }
  std::uint64_t interventions() const noexcept { return interventions_; }
  /// How often no point was in view of both cameras (pointing apart, or crossed too near) and the
  /// experimenter returned the head to its rest pose to put the target back.
  std::uint64_t recentred() const noexcept { return recentred_; }
  /// Change what the target does (a protocol switches from training to evaluation); the head stays where it is.
  void set_target(HydraTarget target);
  /// Frames on which tracking failed because of motion blur.
  std::uint64_t blur_losses() const noexcept { return blur_losses_; }
  std::uint64_t targets_shown() const noexcept { return targets_shown_; }
  /// Project head-frame point p into camera c with the given joint angles (for tests).
  static std::optional<std::array<double, 2>> project(const HydraOptions& o, const std::array<double, 4>& angles,
                                                      int camera, const std::array<double, 3>& p) noexcept;

 private:
  void frame();
  void start_target();
  double rest_lateral() const noexcept;
  void move_target(double dt);
  void place_static_target();
  std::array<double, 3> fixation_point() const noexcept;
  /// Whether p is within `fraction` of the frame of every camera with an included axis.
  bool in_view(const std::array<double, 3>& p, double fraction) const noexcept;
  /// A point both cameras see, if any.
  std::optional<std::array<double, 3>> common_view_point() const noexcept;
  void recentre();
  /// The weight's position on its arc at pendulum angle phi.
  std::array<double, 3> pendulum_point(double phi) const noexcept;
  /// The pendulum angle at which both cameras see the weight nearest their image centres, if any.
  std::optional<double> binocular_swing_angle() const noexcept;
  void track() noexcept;
  void compose();

  HydraOptions options_;
  Rng rng_{1};
  std::array<double, 4> angle_{}, velocity_{}, command_{}, applied_{};
  HydraScene scene_;
  // Target motion.
  double phi_ = 0.0, phi_dot_ = 0.0;           // pendulum
  std::array<double, 3> elastic_v_{}, elastic_rest_{0.8, 0.0, 0.0};  // elastic: velocity, rest point
  double until_change_ = 0.0, cover_left_ = 0.0;
  std::array<std::array<double, 3>, 3> board_{};  // apparatus static targets
  int current_ = -1;                            // apparatus: -1 the weight, else a board target
  // Tracking, per camera.
  std::array<std::array<double, 2>, 2> seen_{}, previous_seen_{};
  std::array<bool, 2> seen_valid_{}, previous_valid_{};
  bool tracked_ = false;
  std::uint64_t blur_losses_ = 0, targets_shown_ = 0, interventions_ = 0, recentred_ = 0;
  std::vector<double> state_;
  double reward_base_ = 0.0;
};

/// A PD controller on the image error per included joint (the hand-coded
/// reference): each verge joint servos its camera's x error, tilt the mean y
/// error, pan the mean x error of the included cameras.
class HydraBaseline final : public Controller {
 public:
  /// Gains in rad/s per unit of normalised error and velocity, for the head
  /// and cameras of `options` (its joint speed at a command of 1 and its image shape).
  explicit HydraBaseline(const HydraOptions& options, double kp = 1.0, double kd = 0.6)
      : config_(options.config), kp_(kp), kd_(kd), speed_(options.max_velocity[3]),
        aspect_(static_cast<double>(options.height) / options.width) {}
  void act(std::span<const double> state, std::span<double> action) override;

 private:
  HydraConfig config_;
  double kp_, kd_, speed_, aspect_;
};

/// The head's evaluation protocol: `train_actions` of learning on one
/// target regime, then learning off (greedy) on static targets and on the
/// swinging target. Metrics: RMS pixel error, settle time and steady-state
/// error on static steps, pursuit lag on the swing (Table 7.1).
struct HydraProtocol {
  HydraOptions plant;
  HydraTarget train = HydraTarget::static_steps;
  long train_actions = 3000;
  double evaluate_seconds = 30.0;  ///< per evaluation regime
  double settle_pixels = 5.0;      ///< |error| within which a fixation counts as settled
  double recover_seconds = 1.0;    ///< out of view this long, the target is moved back into view
  /// A run "fixates and pursues" when, with learning off, its RMS error is within these on static targets
  /// (under half the random controller's) and on the swinging target (below the random controller's,
  /// about 82 px), with the target in view of its cameras this fraction of the swing, and every included
  /// joint moving (angle standard deviation over both evaluations of at least `joint_used_rad`).
  double competent_static_px = 40.0, competent_swing_px = 70.0, competent_in_view = 0.75, joint_used_rad = 0.01;
  bool realtime = false;
  Delays delays;                   ///< the camera's delay in actions; encoders read faster (Delays::faster)
  /// Actions in a reported block of training (10 s).
  int block_actions() const noexcept;
  /// Progress units of a run: the training blocks, then the two evaluations.
  int units() const noexcept;
  std::string validate() const;
};

/// The delays of the head: the camera `camera_actions` late, the joint
/// encoders (angle and velocity components) not late, no pending commands
/// appended (the joint velocity in the state is the last command, Fig 7.6).
Delays hydra_delays(const HydraConfig& config, int camera_actions);

RunResult run_hydra_protocol(Controller& controller, const HydraProtocol& protocol, std::uint64_t seed,
                             const Progress& progress = {}, const Trace& trace = {});

}  // namespace wirefit::sim
