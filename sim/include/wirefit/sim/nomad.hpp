#pragma once
/// @file
/// The simulated Nomad 200 (thesis Chapter 6): a non-holonomic mobile robot
/// driven by translation and rotation velocity commands, with wheel
/// encoders, drifting odometry, an infra-red ring used only to veto
/// (§6.4.1, §5.4), and a forward-and-downward monocular camera whose vision
/// is simulated at the level the learner sees it: the 5x7 carpet match
/// matrix (Fig 6.4) filtered by Eq 6.2, and a tracked target's image
/// coordinates (§6.3). Frames come at 30 Hz and an action every three
/// frames (10 Hz, §6.4.2), with sensing and actuation delays in frames.
///
/// Two behaviours share the robot (Fig 6.3): wandering (behaviour 0, Fig
/// 6.8) and target pursuit by visual servoing (behaviour 1, Fig 6.10).
/// docs/NOMAD.md documents every constant and choice.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "wirefit/common/random.hpp"
#include "wirefit/common/replay_transform.hpp"
#include "wirefit/sim/nomad_world.hpp"
#include "wirefit/sim/plant.hpp"

namespace wirefit::sim {

/// Where the camera sits on the robot and what it sees (§6.2, Fig 6.2, Fig 6.14).
struct CameraMount {
  double height = 1.0;    ///< lens above the floor, m
  double tilt = 0.61;     ///< down from horizontal, rad (35 degrees)
  double yaw = 0.0;       ///< from the translation axis, rad (positive: to the left); Fig 6.14 misaligns it
  double forward = 0.1;   ///< lens ahead of the robot's centre, m
  double left = 0.0;      ///< lens left of the robot's centre, m
  double hfov = 0.852;    ///< horizontal field of view, rad (48.8 degrees, the EVI-D30 at its widest)
  double aspect = 0.75;   ///< tan(vertical half-angle) / tan(horizontal half-angle) (4:3 image)
  /// The misaligned mounting of Fig 6.14: turned 30 degrees to the left and
  /// set 0.15 m off the axis.
  static CameraMount misaligned();
};

/// A robot's pose in the world: position (m) and heading (rad, anticlockwise from +x).
struct Pose {
  double x = 0.0, y = 0.0, heading = 0.0;
};

/// A point in the image: u to the right, v down, both in [-1, 1] across the view.
struct ImagePoint {
  double u = 0.0, v = 0.0;
};

/// Pinhole projection for a camera on a robot.
class Camera {
 public:
  explicit Camera(const CameraMount& mount) : mount_(mount) {}
  const CameraMount& mount() const noexcept { return mount_; }
  /// The lens position in the world (x, y, z).
  std::array<double, 3> lens(const Pose& robot) const noexcept;
  /// The image point of world point (x, y, z); nullopt behind the lens.
  /// The point may fall outside [-1, 1] (out of view).
  std::optional<ImagePoint> project(const Pose& robot, double x, double y, double z) const noexcept;
  /// The direction (world frame, not normalised) of the ray through image point p.
  std::array<double, 3> ray(const Pose& robot, ImagePoint p) const noexcept;
  /// Where the ray through p meets the horizontal plane at height z; nullopt
  /// when it never descends to it.
  std::optional<std::array<double, 2>> on_plane(const Pose& robot, ImagePoint p, double z) const noexcept;

 private:
  CameraMount mount_;
};

/// The carpet match matrix: 5 rows (top, far, to bottom, near) by 7 columns
/// (left to right) of mismatch with the carpet template, 0 (carpet) to 1.
inline constexpr int kCarpetRows = 5, kCarpetCols = 7, kCarpetCells = kCarpetRows * kCarpetCols;
using CarpetMatrix = std::array<double, kCarpetCells>;

/// Eq 6.2: smooth the raw matches horizontally (beta), carry a non-carpet
/// region upward ("a region above a non-carpet region is non-carpet": the
/// max with the smoothed row below), and between frames (alpha). At the
/// extreme columns the missing neighbour's weight stays with the cell; the
/// lowermost row has no row below. `previous` is last frame's smoothed
/// matrix, or nullptr for the first frame (no memory yet).
CarpetMatrix smooth_carpet(const CarpetMatrix& raw, const CarpetMatrix* previous, double alpha, double beta) noexcept;

/// Everything about the robot, its sensors and its tasks that can be set.
struct NomadOptions {
  std::string map = "office";
  CameraMount camera;
  // The robot (Nomad 200).
  double radius = 0.27;                ///< m
  double max_translation = 0.5;        ///< m/s at T = 1
  double max_rotation = 0.8;           ///< rad/s at R = 1
  double motor_acceleration = 1.0;     ///< m/s^2 the wheels can deliver
  double motor_angular_acceleration = 2.0;  ///< rad/s^2
  // Wheel encoders and odometry.
  double encoder_noise = 0.02;         ///< standard deviation of a measured velocity, in command units
  double encoder_glitch = 0.0;         ///< chance per action of a wild encoder reading (6.7.1)
  double odometry_scale = 0.02;        ///< odometry's error in distance travelled (fraction)
  double odometry_turn = 0.03;         ///< odometry's error in angle turned (fraction)
  // Vision.
  double carpet_noise = 0.05;          ///< standard deviation of a raw match, per cell and frame
  double lighting = 0.2;               ///< largest mismatch that lighting adds to carpet (shadows)
  double alpha = 0.3;                  ///< Eq 6.2: weight of the previous frame
  double beta = 0.2;                   ///< Eq 6.2: weight of each horizontal neighbour
  int samples = 2;                     ///< rays per cell side (samples^2 per cell)
  double non_carpet = 0.5;             ///< a smoothed match above this is not carpet (interest operator, baseline)
  double track_noise = 0.01;           ///< standard deviation of a tracked image coordinate, per frame
  double track_loss = 0.0005;          ///< chance per frame that the template match fails (target lost)
  double track_range = 4.0;            ///< m; farther targets are too small to track
  // Infra-red ring (vetoes only; never in the state).
  int ir_sensors = 16;
  double ir_range = 0.8;               ///< m from the robot's surface
  double ir_noise = 0.01;              ///< m
  double veto_margin = 0.12;           ///< m of clearance kept beyond the stopping distance
  /// What a vetoed command becomes: zero motion, or no translation and a
  /// turn away from the nearest point the ring sees (a hard-wired reflex,
  /// so that a robot whose camera cannot see what stops it is not held
  /// still for ever).
  enum class VetoAction { stop, turn_away } veto_action = VetoAction::turn_away;
  // Timing.
  double frame_period = 1.0 / 30.0;    ///< s (30 Hz frames)
  int frames_per_action = 3;           ///< 10 Hz actions
  int sensing_frames = 1;              ///< image processing latency, frames
  int actuation_frames = 1;            ///< command latency, frames
  // Rewards (raw; the learner compresses them, Eq 3.6).
  double wander_carpet = 1.0;          ///< Fig 6.8: -sum C * row, nearer rows weighted more
  double wander_forward = 0.5;         ///< Fig 6.8: +t
  double wander_smooth = 0.25;         ///< Fig 6.8: -((T - t)^2 + (R - r)^2)
  double servo_error = 1.0;            ///< Fig 6.10: -sqrt(x^2 + y^2)
  double servo_energy = 0.05;          ///< Fig 6.10: -(T^2 + R^2)
  double servo_smooth = 0.1;           ///< Fig 6.10: -((T - t)^2 + (R - r)^2)
  /// Which measured velocities the smooth-motion terms compare the command
  /// with: the state's, measured before the action (a change of command is
  /// penalised), or the next state's (a command the robot did not follow is).
  bool smooth_against_next = false;
  ImagePoint goal{0.0, 0.5};           ///< where pursuit brings the target: the lower middle (Fig 6.5)
  double image_velocity_scale = 0.5;   ///< state: image units per second times this

  /// Empty when usable, else what is wrong.
  std::string validate() const;
};

/// What a behaviour's state holds: the carpet matrix then (t, r) for
/// wandering; (x, y) error, (dx, dy) image velocity and (t, r) for pursuit.
inline constexpr int kWanderStateSize = kCarpetCells + 2, kServoStateSize = 6;

/// The simulated Nomad 200 with its two behaviours: 0 wander, 1 servo.
class NomadPlant final : public Plant {
 public:
  static constexpr int kWander = 0, kServo = 1;
  /// Throws std::invalid_argument for bad options or map.
  explicit NomadPlant(const NomadOptions& options);
  NomadPlant(const NomadOptions& options, World world);

  std::string_view name() const noexcept override { return "nomad"; }
  int behaviour_count() const noexcept override { return 2; }
  std::string_view behaviour_name(int b) const noexcept override { return b == kWander ? "wander" : "servo"; }
  int state_size(int b) const noexcept override { return b == kWander ? kWanderStateSize : kServoStateSize; }
  int action_size() const noexcept override { return 2; }
  double control_period() const noexcept override {
    return options_.frame_period * options_.frames_per_action;
  }
  void reset(std::uint64_t seed) override;
  std::span<const double> state(int b) const noexcept override {
    return b == kWander ? std::span<const double>(wander_state_) : std::span<const double>(servo_state_);
  }
  /// Pursuit's state is valid while a target is tracked (§5.1).
  bool state_valid(int b) const noexcept override { return b == kWander || servo_valid_; }
  void step(std::span<const double> action, std::span<StepResult> results) override;
  /// The infra-red veto (§6.4.1): a command that, followed for one action
  /// and then braked to rest, would bring the robot within the margin of a
  /// point the ring sees, becomes zero motion. Turning in place is never
  /// vetoed (the robot is round).
  bool veto(std::span<const double> proposed, std::span<double> actual) override;
  /// Eq 5.4: the step's reward with the proposed command in the action terms.
  double vetoed_reward(int b, std::span<const double> proposed, const StepResult& executed) const override;

  // For protocols, baselines, tests and plots.
  const NomadOptions& options() const noexcept { return options_; }
  const World& world() const noexcept { return world_; }
  const Camera& camera() const noexcept { return camera_; }
  const Pose& pose() const noexcept { return pose_; }
  const Pose& odometry() const noexcept { return odometry_; }
  /// The robot's actual velocities, in command units.
  double translation() const noexcept { return v_ / options_.max_translation; }
  double rotation() const noexcept { return w_ / options_.max_rotation; }
  /// The infra-red ring's last readings, m from the robot's surface (ir_range: nothing seen).
  std::span<const double> infrared() const noexcept { return ir_; }
  /// The smoothed carpet matrix of the newest frame (the state's is `sensing_frames` older).
  const CarpetMatrix& carpet() const noexcept { return frames_[newest_].carpet; }
  /// The raw matrix of the newest frame.
  const CarpetMatrix& raw_carpet() const noexcept { return raw_; }
  /// The tracked target: its ball's index in the world's obstacles, or -1.
  int target() const noexcept { return target_; }
  /// Targets acquired since reset (each new track counts).
  int acquisitions() const noexcept { return acquisitions_; }
  /// The tracked target's true image point now (nullopt: none tracked).
  std::optional<ImagePoint> target_image() const noexcept;
  /// Distance, in image units, from the tracked target's true image point to the goal.
  double goal_error() const noexcept;
  /// Collisions since reset (each ends a trial: the robot is put down elsewhere).
  int collisions() const noexcept { return collisions_; }
  bool collided() const noexcept { return collided_; }  ///< in the last step
  double distance_travelled() const noexcept { return travelled_; }

  /// Place ball `ball` (an index into `World::balls()`) at (x, y).
  void place_ball(std::size_t ball, double x, double y);
  /// Put the robot at `pose`, at rest.
  void place_robot(const Pose& pose);
  /// A random pose with at least `clearance` m of free space around it.
  Pose free_pose(double clearance);
  /// Forget the tracked target (a protocol collected or removed it).
  void drop_target();
  /// Sense afresh where the robot stands (after placing things): the
  /// smoothing memory and the frame pipeline restart, the interest operator
  /// may acquire a target, and the states are recomposed.
  void sense_now();
  Rng& rng() noexcept { return rng_; }

 private:
  struct Frame {
    CarpetMatrix carpet{};
    bool tracked = false;
    int target = -1;
    ImagePoint seen;  // the tracker's measurement
  };
  void frame(bool first);                 // capture and process one video frame
  void vision(CarpetMatrix& raw) noexcept;
  double mismatch_along(ImagePoint p) noexcept;
  bool visible(int ball, ImagePoint& at) const noexcept;
  void track() noexcept;
  void read_infrared() noexcept;
  void compose(const Frame& previous_sensed);
  double roughness(double T, double R) const noexcept;
  double wander_action_terms(double T, double R) const noexcept;
  double servo_action_terms(double T, double R) const noexcept;
  const Frame& sensed() const noexcept;

  NomadOptions options_;
  World world_, initial_;
  Camera camera_;
  Rng rng_{1};
  double shadow_phase_[4]{};
  Pose pose_, odometry_;
  double v_ = 0.0, w_ = 0.0;           // actual velocities
  double measured_t_ = 0.0, measured_r_ = 0.0;
  double before_t_ = 0.0, before_r_ = 0.0;  // the velocities measured before the last action
  std::array<double, 2> command_{};    // what the motors obey
  std::vector<double> ir_;
  CarpetMatrix raw_{};
  std::vector<Frame> frames_;          // ring of the last sensing_frames + 1 frames
  std::size_t newest_ = 0;
  bool have_memory_ = false;
  int target_ = -1, acquisitions_ = 0;
  ImagePoint seen_;
  int collisions_ = 0;
  bool collided_ = false;
  double travelled_ = 0.0;
  // The composed states and what the reward's action terms need.
  std::vector<double> wander_state_, servo_state_;
  bool servo_valid_ = false;
  int servo_target_ = -1;
  ImagePoint servo_seen_;
  double wander_base_ = 0.0, servo_base_ = 0.0;
};

/// The robot's mirror image (§2.4.1) in each behaviour's terms, for an
/// aligned camera: left and right swap (the carpet matrix's columns, the
/// image x error and velocity), and every rotation (measured, commanded,
/// pending) changes sign.
void nomad_wander_mirror(MutableExperience& e) noexcept;
void nomad_servo_mirror(MutableExperience& e) noexcept;

/// Cheng and Zelinsky's hard-wired wandering (Fig 6.7): toward the longest
/// uninterrupted vertical strip of carpet, rotating when there is none;
/// never backward. Acts on the wandering state. Held still by the safety
/// system (it commands forward but the encoders read rest for 3 actions), it
/// turns in place for 10 actions.
class WanderBaseline final : public Controller {
 public:
  explicit WanderBaseline(double non_carpet = 0.5) : non_carpet_(non_carpet) {}
  void act(std::span<const double> state, std::span<double> action) override;

 private:
  double non_carpet_;
  double previous_forward_ = 0.0;
  int held_ = 0, escape_ = 0;
};

/// A servo controller from the calibrated geometry: the target's and the
/// goal's image points back-projected to the floor in the robot's frame,
/// and the non-holonomic law that moves the one onto the other. Acts on the
/// pursuit state.
class ServoBaseline final : public Controller {
 public:
  explicit ServoBaseline(const NomadOptions& options, double gain = 1.0);
  void act(std::span<const double> state, std::span<double> action) override;

 private:
  NomadOptions options_;
  Camera camera_;
  double gain_;
};

}  // namespace wirefit::sim
