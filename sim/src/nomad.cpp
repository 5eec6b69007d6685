#include "wirefit/sim/nomad.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "motion.hpp"

namespace wirefit::sim {
namespace {

constexpr double kPi = std::numbers::pi;

double clamp1(double x) noexcept { return std::clamp(x, -1.0, 1.0); }


double wrap(double a) noexcept { return std::remainder(a, 2.0 * kPi); }

/// Midpoint integration of a pose moving at `v` along its heading while turning at `w`, for `dt`.
void advance(Pose& p, double v, double w, double dt) noexcept {
  const double mid = p.heading + 0.5 * w * dt;
  p.x += v * std::cos(mid) * dt;
  p.y += v * std::sin(mid) * dt;
  p.heading += w * dt;
}

}  // namespace

CameraMount CameraMount::misaligned() {
  CameraMount m;
  m.yaw = 30.0 * kPi / 180.0;
  m.left = 0.15;
  return m;
}

std::array<double, 3> Camera::lens(const Pose& robot) const noexcept {
  const double c = std::cos(robot.heading), s = std::sin(robot.heading);
  return {robot.x + c * mount_.forward - s * mount_.left, robot.y + s * mount_.forward + c * mount_.left,
          mount_.height};
}

namespace {

struct Axes {
  std::array<double, 3> forward, right, down;
};

// The camera's axes in the world: forward along the optical axis (turned by
// the heading and the mount's yaw, tilted down), right, and down = forward x right.
Axes axes(const CameraMount& m, const Pose& robot) noexcept {
  const double a = robot.heading + m.yaw, ct = std::cos(m.tilt), st = std::sin(m.tilt);
  const double ca = std::cos(a), sa = std::sin(a);
  return {{ca * ct, sa * ct, -st}, {sa, -ca, 0.0}, {-st * ca, -st * sa, -ct}};
}

double dot(const std::array<double, 3>& a, const std::array<double, 3>& b) noexcept {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

}  // namespace

std::optional<ImagePoint> Camera::project(const Pose& robot, double x, double y, double z) const noexcept {
  const auto l = lens(robot);
  const Axes e = axes(mount_, robot);
  const std::array<double, 3> q{x - l[0], y - l[1], z - l[2]};
  const double depth = dot(q, e.forward);
  if (depth <= 1e-9) return std::nullopt;
  const double th = std::tan(mount_.hfov / 2.0), tv = th * mount_.aspect;
  return ImagePoint{dot(q, e.right) / depth / th, dot(q, e.down) / depth / tv};
}

std::array<double, 3> Camera::ray(const Pose& robot, ImagePoint p) const noexcept {
  const Axes e = axes(mount_, robot);
  const double th = std::tan(mount_.hfov / 2.0), tv = th * mount_.aspect;
  std::array<double, 3> d{};
  for (int i = 0; i < 3; ++i) d[i] = e.forward[i] + p.u * th * e.right[i] + p.v * tv * e.down[i];
  return d;
}

std::optional<std::array<double, 2>> Camera::on_plane(const Pose& robot, ImagePoint p, double z) const noexcept {
  const auto l = lens(robot);
  const auto d = ray(robot, p);
  if (d[2] >= -1e-12 || z >= l[2]) return std::nullopt;
  const double s = (z - l[2]) / d[2];
  return std::array<double, 2>{l[0] + s * d[0], l[1] + s * d[1]};
}

CarpetMatrix smooth_carpet(const CarpetMatrix& raw, const CarpetMatrix* previous, double alpha,
                           double beta) noexcept {
  CarpetMatrix out{};
  auto at = [](const CarpetMatrix& m, int r, int c) { return m[static_cast<std::size_t>(r * kCarpetCols + c)]; };
  for (int r = kCarpetRows - 1; r >= 0; --r) {  // from the lowermost (nearest) row up
    for (int c = 0; c < kCarpetCols; ++c) {
      // Eq 6.2's horizontal smoothing; at the extreme columns the missing
      // neighbour's weight stays with the cell.
      double h = (1.0 - 2.0 * beta) * at(raw, r, c);
      h += beta * at(raw, r, c > 0 ? c - 1 : c);
      h += beta * at(raw, r, c + 1 < kCarpetCols ? c + 1 : c);
      // "A region above a non-carpet region is non-carpet."
      const double m = r == kCarpetRows - 1 ? h : std::max(h, at(out, r + 1, c));
      out[static_cast<std::size_t>(r * kCarpetCols + c)] =
          previous != nullptr ? (1.0 - alpha) * m + alpha * at(*previous, r, c) : m;
    }
  }
  return out;
}

std::string NomadOptions::validate() const {
  if (!(camera.height > 0.05 && camera.height < 5.0)) return "--camera-height must be in (0.05, 5) m";
  if (!(camera.tilt > 0.0 && camera.tilt < kPi / 2)) return "--camera-tilt must be in (0, 90) degrees";
  if (!(std::abs(camera.yaw) <= kPi / 2)) return "--camera-yaw must be within +-90 degrees";
  if (!(camera.hfov > 0.05 && camera.hfov < 3.0)) return "the field of view must be in (3, 170) degrees";
  if (!(radius > 0.05 && max_translation > 0.0 && max_rotation > 0.0 && motor_acceleration > 0.0 &&
        motor_angular_acceleration > 0.0)) {
    return "the robot's radius, speeds and accelerations must be positive";
  }
  for (double x : {encoder_noise, carpet_noise, lighting, track_noise, ir_noise, veto_margin,
                   odometry_scale, odometry_turn}) {
    if (!(x >= 0.0 && x <= 10.0)) return "noise, lighting, margin and odometry errors must be in [0, 10]";
  }
  for (double p : {encoder_glitch, track_loss}) {
    if (!(p >= 0.0 && p <= 1.0)) return "--encoder-glitch and --track-loss must be probabilities in [0, 1]";
  }
  if (!(alpha >= 0.0 && alpha < 1.0)) return "--carpet-alpha (Eq 6.2) must be in [0, 1)";
  if (!(beta >= 0.0 && beta <= 0.5)) return "--carpet-beta (Eq 6.2) must be in [0, 0.5]";
  if (samples < 1 || samples > 8) return "rays per cell side must be in [1, 8]";
  if (ir_sensors < 4 || ir_sensors > 64) return "the infra-red ring needs 4 to 64 sensors";
  if (frames_per_action < 1 || frames_per_action > 30) return "frames per action must be in [1, 30]";
  if (sensing_frames < 0 || sensing_frames > 30) return "--sensing-frames must be in [0, 30]";
  if (actuation_frames < 0 || actuation_frames >= frames_per_action) {
    return "--actuation-frames must be in [0, frames per action)";
  }
  if (!(std::abs(goal.u) < 1.0 && std::abs(goal.v) < 1.0)) return "the goal must be inside the view";
  if (!(track_range > 0.0 && ir_range > 0.0)) return "ranges must be positive";
  return {};
}

NomadPlant::NomadPlant(const NomadOptions& options) : NomadPlant(options, World::load(options.map)) {}

NomadPlant::NomadPlant(const NomadOptions& options, World world)
    : options_(options), world_(std::move(world)), camera_(options.camera) {
  if (const std::string problem = options_.validate(); !problem.empty()) throw std::invalid_argument(problem);
  if (world_.clearance(world_.start_x(), world_.start_y()) < options_.radius) {
    throw std::invalid_argument("the map's start is inside an obstacle (the robot's radius is " +
                                std::to_string(options_.radius) + " m)");
  }
  initial_ = world_;
  ir_.assign(static_cast<std::size_t>(options_.ir_sensors), options_.ir_range);
  frames_.assign(static_cast<std::size_t>(options_.sensing_frames) + 1, Frame{});
  wander_state_.assign(kWanderStateSize, 0.0);
  servo_state_.assign(kServoStateSize, 0.0);
  reset(1);
}

void NomadPlant::reset(std::uint64_t seed) {
  rng_.reseed(seed);
  world_ = initial_;
  for (double& p : shadow_phase_) p = rng_.uniform(0.0, 2.0 * kPi);
  collisions_ = 0;
  acquisitions_ = 0;
  travelled_ = 0.0;
  place_robot(Pose{world_.start_x(), world_.start_y(), world_.start_heading()});
  sense_now();
}

void NomadPlant::place_robot(const Pose& pose) {
  pose_ = odometry_ = pose;
  v_ = w_ = 0.0;
  command_ = {0.0, 0.0};
}

void NomadPlant::place_ball(std::size_t ball, double x, double y) {
  Obstacle& o = world_.obstacle(world_.balls().at(ball));
  o.circle.x = x;
  o.circle.y = y;
}

Pose NomadPlant::free_pose(double clearance) {
  for (int attempt = 0; attempt < 10000; ++attempt) {
    const double x = rng_.uniform(0.0, world_.width()), y = rng_.uniform(0.0, world_.height());
    if (world_.clearance(x, y) < clearance) continue;
    bool near_ball = false;
    for (std::size_t b : world_.balls()) {
      const Circle& c = world_.obstacles()[b].circle;
      near_ball = near_ball || std::hypot(c.x - x, c.y - y) < options_.radius + c.r + 0.2;
    }
    if (!near_ball) return Pose{x, y, rng_.uniform(-kPi, kPi)};
  }
  throw std::runtime_error("the map has no free place with " + std::to_string(clearance) + " m of clearance");
}

void NomadPlant::drop_target() {
  target_ = -1;
  for (Frame& f : frames_) f.tracked = false, f.target = -1;
}

void NomadPlant::sense_now() {
  have_memory_ = false;
  target_ = -1;
  frame(true);
  read_infrared();
  measured_t_ = translation();
  measured_r_ = rotation();
  before_t_ = measured_t_;
  before_r_ = measured_r_;
  servo_valid_ = false;
  servo_target_ = -1;
  compose(frames_[newest_]);
}

// The mismatch with carpet of what the ray through p sees first: an
// obstacle's side or top (the ground-plane constraint), a tile, or carpet
// under the lighting.
double NomadPlant::mismatch_along(ImagePoint p) noexcept {
  const auto l = camera_.lens(pose_);
  const auto d = camera_.ray(pose_, p);
  const double across = std::hypot(d[0], d[1]);
  if (across < 1e-12) return 1.0;
  const double gx = d[0] / across, gy = d[1] / across, slope = -d[2] / across;  // drop per metre
  const double floor_at = slope > 1e-9 ? l[2] / slope : std::numeric_limits<double>::infinity();
  const double range = std::min(floor_at, 100.0);
  double nearest = std::numeric_limits<double>::infinity(), contrast = 1.0;
  for (const Obstacle& o : world_.obstacles()) {
    const auto c = World::cross(o, l[0], l[1], gx, gy, range);
    if (!c) continue;
    double hit = std::numeric_limits<double>::infinity();
    if (l[2] - slope * c->entry <= o.height) {
      hit = c->entry;  // its side
    } else if (slope > 1e-9) {
      const double top = (l[2] - o.height) / slope;
      if (top >= c->entry && top <= c->exit) hit = top;  // its top
    }
    if (hit < nearest) nearest = hit, contrast = o.contrast;
  }
  if (nearest <= range) return contrast;
  if (!std::isfinite(floor_at)) return 1.0;
  const double x = l[0] + gx * floor_at, y = l[1] + gy * floor_at;
  if (!world_.carpet(x, y)) return 0.9;
  // Lighting varies over the floor (6.3: "Lighting varied throughout the corridors").
  const double shade = 0.25 * (2.0 + std::sin(0.8 * x + shadow_phase_[0]) * std::sin(0.6 * y + shadow_phase_[1]) +
                               std::sin(0.37 * x + 0.53 * y + shadow_phase_[2]));
  return options_.lighting * std::clamp(shade, 0.0, 1.0);
}

void NomadPlant::vision(CarpetMatrix& raw) noexcept {
  const int s = options_.samples;
  for (int r = 0; r < kCarpetRows; ++r) {
    for (int c = 0; c < kCarpetCols; ++c) {
      double sum = 0.0;
      for (int i = 0; i < s; ++i) {
        for (int j = 0; j < s; ++j) {
          const ImagePoint p{-1.0 + (c + (i + 0.5) / s) * 2.0 / kCarpetCols,
                             -1.0 + (r + (j + 0.5) / s) * 2.0 / kCarpetRows};
          sum += mismatch_along(p);
        }
      }
      raw[static_cast<std::size_t>(r * kCarpetCols + c)] =
          std::clamp(sum / (s * s) + options_.carpet_noise * rng_.normal(), 0.0, 1.0);
    }
  }
}

bool NomadPlant::visible(int ball, ImagePoint& at) const noexcept {
  const Circle& b = world_.obstacles()[static_cast<std::size_t>(ball)].circle;
  const auto l = camera_.lens(pose_);
  const double dx = b.x - l[0], dy = b.y - l[1], distance = std::hypot(dx, dy);
  if (distance > options_.track_range || distance < 1e-6) return false;
  const auto p = camera_.project(pose_, b.x, b.y, b.r);
  if (!p || std::abs(p->u) > 1.0 || std::abs(p->v) > 1.0) return false;
  // Occlusion: the line of sight to the ball's centre passes an obstacle below its top.
  const double gx = dx / distance, gy = dy / distance, slope = (l[2] - b.r) / distance;
  for (std::size_t i = 0; i < world_.obstacles().size(); ++i) {
    if (static_cast<int>(i) == ball) continue;
    const Obstacle& o = world_.obstacles()[i];
    const auto c = World::cross(o, l[0], l[1], gx, gy, distance - b.r);
    if (c && l[2] - slope * c->entry <= o.height) return false;
  }
  at = *p;
  return true;
}

// Target tracking by template (6.3): the tracked ball's image point with
// noise while it stays in view, unoccluded and matched; the interest
// operator (not carpet, surrounded by carpet) picks a new one otherwise.
void NomadPlant::track() noexcept {
  Frame& f = frames_[newest_];
  ImagePoint at;
  if (target_ >= 0 && (!visible(target_, at) || rng_.uniform() < options_.track_loss)) target_ = -1;
  if (target_ < 0) {
    for (std::size_t b : world_.balls()) {
      if (!visible(static_cast<int>(b), at) || std::abs(at.u) > 0.9 || std::abs(at.v) > 0.9) continue;
      const int row = std::clamp(static_cast<int>((at.v + 1.0) / 2.0 * kCarpetRows), 0, kCarpetRows - 1);
      const int col = std::clamp(static_cast<int>((at.u + 1.0) / 2.0 * kCarpetCols), 0, kCarpetCols - 1);
      if (row < 1 || row > kCarpetRows - 2 || col < 1 || col > kCarpetCols - 2) continue;
      // Surrounded by carpet: the raw matches of the cells around it (Eq 6.2
      // marks everything above an object non-carpet), leaving out the cells
      // the ball's own image covers.
      const Circle& ball = world_.obstacles()[b].circle;
      const auto l = camera_.lens(pose_);
      const double size = ball.r / std::max(0.1, std::hypot(ball.x - l[0], ball.y - l[1])) /
                          std::tan(options_.camera.hfov / 2.0);
      bool surrounded = true;
      for (int r = row - 1; r <= row + 1; ++r) {
        for (int c = col - 1; c <= col + 1; ++c) {
          const double u0 = -1.0 + 2.0 * c / kCarpetCols, u1 = u0 + 2.0 / kCarpetCols;
          const double v0 = -1.0 + 2.0 * r / kCarpetRows, v1 = v0 + 2.0 / kCarpetRows;
          const double du = std::max({u0 - at.u, 0.0, at.u - u1}), dv = std::max({v0 - at.v, 0.0, at.v - v1});
          const bool covered = std::hypot(du, dv / options_.camera.aspect) < size;
          if (!covered && raw_[static_cast<std::size_t>(r * kCarpetCols + c)] > options_.non_carpet) {
            surrounded = false;
          }
        }
      }
      if (!surrounded) continue;
      target_ = static_cast<int>(b);
      ++acquisitions_;
      break;
    }
  }
  f.tracked = target_ >= 0;
  f.target = target_;
  if (f.tracked) {
    f.seen = {at.u + options_.track_noise * rng_.normal(), at.v + options_.track_noise * rng_.normal()};
  }
}

void NomadPlant::frame(bool first) {
  vision(raw_);
  const CarpetMatrix smoothed =
      smooth_carpet(raw_, have_memory_ ? &frames_[newest_].carpet : nullptr, options_.alpha, options_.beta);
  have_memory_ = true;
  newest_ = (newest_ + 1) % frames_.size();
  frames_[newest_].carpet = smoothed;
  track();
  if (first) {
    for (Frame& f : frames_) f = frames_[newest_];
  }
}

const NomadPlant::Frame& NomadPlant::sensed() const noexcept {
  return frames_[(newest_ + 1) % frames_.size()];  // sensing_frames older than the newest
}

void NomadPlant::read_infrared() noexcept {
  const std::size_t n = ir_.size();
  for (std::size_t k = 0; k < n; ++k) {
    const double a = pose_.heading + 2.0 * kPi * static_cast<double>(k) / static_cast<double>(n);
    const double dx = std::cos(a), dy = std::sin(a), reach = options_.radius + options_.ir_range;
    double nearest = reach;
    for (const Obstacle& o : world_.obstacles()) {
      if (o.height < 0.3) continue;  // the ring sits 0.3 m up: balls pass under it
      if (const auto c = World::cross(o, pose_.x, pose_.y, dx, dy, reach)) nearest = std::min(nearest, c->entry);
    }
    ir_[k] = std::clamp(nearest - options_.radius + options_.ir_noise * rng_.normal(), 0.0, options_.ir_range);
  }
}

double NomadPlant::roughness(double T, double R) const noexcept {
  const double t = options_.smooth_against_next ? measured_t_ : before_t_;
  const double r = options_.smooth_against_next ? measured_r_ : before_r_;
  return (T - t) * (T - t) + (R - r) * (R - r);
}

double NomadPlant::wander_action_terms(double T, double R) const noexcept {
  // Fig 6.8: -{(T - t)^2 + (R - r)^2}, smooth motion.
  return -options_.wander_smooth * roughness(T, R);
}

double NomadPlant::servo_action_terms(double T, double R) const noexcept {
  // Fig 6.10: -T^2 - R^2 (saving energy) and -{(T - t)^2 + (R - r)^2} (smooth motion).
  return -options_.servo_energy * (T * T + R * R) - options_.servo_smooth * roughness(T, R);
}

void NomadPlant::compose(const Frame& s) {
  // Wandering (Fig 6.8): the carpet matrix and the measured velocities.
  std::copy(s.carpet.begin(), s.carpet.end(), wander_state_.begin());
  wander_state_[kCarpetCells] = measured_t_;
  wander_state_[kCarpetCells + 1] = measured_r_;
  double weighted = 0.0;
  for (int r = 0; r < kCarpetRows; ++r) {
    for (int c = 0; c < kCarpetCols; ++c) weighted += s.carpet[static_cast<std::size_t>(r * kCarpetCols + c)] * (r + 1);
  }
  // -sum C * row (rows numbered 1 at the top to 5 nearest), normalised so that a view of nothing but obstacle costs 1.
  wander_base_ = -options_.wander_carpet * weighted / (kCarpetCols * 15.0) + options_.wander_forward * measured_t_;
  // Pursuit (Fig 6.10): pixel error to the goal, pixel velocity, measured velocities.
  const bool was_valid = servo_valid_;
  const int was_target = servo_target_;
  const ImagePoint was_seen = servo_seen_;
  servo_valid_ = s.tracked;
  servo_target_ = s.target;
  if (servo_valid_) {
    servo_seen_ = s.seen;
    const bool same = was_valid && was_target == s.target;
    const double k = options_.image_velocity_scale / control_period();
    servo_state_[0] = s.seen.u - options_.goal.u;
    servo_state_[1] = s.seen.v - options_.goal.v;
    servo_state_[2] = same ? k * (s.seen.u - was_seen.u) : 0.0;
    servo_state_[3] = same ? k * (s.seen.v - was_seen.v) : 0.0;
    servo_base_ = -options_.servo_error * std::hypot(servo_state_[0], servo_state_[1]);
  } else {
    servo_base_ = 0.0;
  }
  servo_state_[4] = measured_t_;
  servo_state_[5] = measured_r_;
}

void NomadPlant::step(std::span<const double> action, std::span<StepResult> results) {
  const double T = clamp1(action[0]), R = clamp1(action[1]);
  const double dt = options_.frame_period;
  for (StepResult& r : results) r = StepResult{};
  before_t_ = measured_t_;
  before_r_ = measured_r_;
  collided_ = false;
  for (int f = 0; f < options_.frames_per_action && !collided_; ++f) {
    if (f == options_.actuation_frames) command_ = {T, R};  // the command arrives late (actuation delay)
    // The motors follow the command within their accelerations.
    v_ = approach(v_, command_[0] * options_.max_translation, options_.motor_acceleration * dt);
    w_ = approach(w_, command_[1] * options_.max_rotation, options_.motor_angular_acceleration * dt);
    advance(pose_, v_, w_, dt);
    pose_.heading = wrap(pose_.heading);
    travelled_ += std::abs(v_) * dt;
    // Odometry integrates the wheels' counts, with scale errors: it drifts.
    advance(odometry_, v_ * (1.0 + options_.odometry_scale), w_ * (1.0 + options_.odometry_turn), dt);
    odometry_.heading = wrap(odometry_.heading);
    if (world_.clearance(pose_.x, pose_.y) < options_.radius) {
      collided_ = true;  // §5.4: a contact ends the trial
      break;
    }
    // Loose balls are pushed aside.
    for (std::size_t b : world_.balls()) {
      Circle& c = world_.obstacle(b).circle;
      const double dx = c.x - pose_.x, dy = c.y - pose_.y, d = std::hypot(dx, dy), reach = options_.radius + c.r;
      if (d < reach && d > 1e-9) c.x = pose_.x + dx / d * (reach + 0.01), c.y = pose_.y + dy / d * (reach + 0.01);
    }
    frame(false);
  }
  if (collided_) {
    ++collisions_;
    place_robot(free_pose(0.8));  // the next trial starts elsewhere
    sense_now();
  } else {
    read_infrared();
    // Wheel encoders (6.4.1): the actual velocities with noise; now and then a wild reading (6.7.1).
    measured_t_ = translation() + options_.encoder_noise * rng_.normal();
    measured_r_ = rotation() + options_.encoder_noise * rng_.normal();
    if (options_.encoder_glitch > 0.0 && rng_.uniform() < options_.encoder_glitch) {
      measured_t_ = -299792458.0 / options_.max_translation;  // "approached the speed of light, backwards!"
    }
    const bool was_valid = servo_valid_;
    const int was_target = servo_target_;
    compose(sensed());
    results[kServo].irrelevant = (was_valid && !servo_valid_) ||  // the target was lost (§5.1)
                                 (was_valid && servo_valid_ && was_target != servo_target_);
  }
  results[kWander].reward = wander_base_ + wander_action_terms(T, R);
  results[kServo].reward = servo_valid_ ? servo_base_ + servo_action_terms(T, R) : 0.0;
  // A collision ends the wandering trial (§5.4); pursuit does not learn across it. The
  // robot goes on elsewhere, so the plant as a whole never terminates.
  results[kWander].terminal = collided_;
  if (collided_) results[kServo].irrelevant = true;
}

bool NomadPlant::veto(std::span<const double> proposed, std::span<double> actual) {
  const double T = clamp1(proposed[0]), R = clamp1(proposed[1]);
  // The obstacle points the ring sees, in the robot's frame.
  const std::size_t n = ir_.size();
  std::array<std::array<double, 2>, 64> seen{};
  std::size_t count = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (ir_[k] >= options_.ir_range) continue;
    const double bearing = 2.0 * kPi * static_cast<double>(k) / static_cast<double>(n), d = options_.radius + ir_[k];
    seen[count++] = {d * std::cos(bearing), d * std::sin(bearing)};
  }
  if (count == 0) return false;
  // Follow the command for one action, then stop as hard as the motors can:
  // does the robot come within the margin of anything the ring sees? (From
  // the encoders' velocities; a wild reading counts as rest.)
  const double dt = options_.frame_period;
  double v = std::abs(measured_t_) < 10.0 ? measured_t_ * options_.max_translation : 0.0;
  double w = std::abs(measured_r_) < 10.0 ? measured_r_ * options_.max_rotation : 0.0;
  Pose ahead;  // in the robot's frame
  const double reach = options_.radius + options_.veto_margin;
  for (int f = 0; f < 300; ++f) {
    const bool commanded = f < options_.frames_per_action;
    v = approach(v, commanded ? T * options_.max_translation : 0.0, options_.motor_acceleration * dt);
    w = approach(w, commanded ? R * options_.max_rotation : 0.0, options_.motor_angular_acceleration * dt);
    advance(ahead, v, w, dt);
    for (std::size_t k = 0; k < count; ++k) {
      // Only points the motion approaches: a point the robot already touches but leaves is no reason to stop.
      const double d = std::hypot(seen[k][0] - ahead.x, seen[k][1] - ahead.y);
      if (d < reach && d < std::hypot(seen[k][0], seen[k][1]) - 1e-9) {
        actual[0] = 0.0;
        actual[1] = 0.0;
        if (options_.veto_action == NomadOptions::VetoAction::turn_away) {
          std::size_t nearest = 0;
          for (std::size_t j = 1; j < count; ++j) {
            if (std::hypot(seen[j][0], seen[j][1]) < std::hypot(seen[nearest][0], seen[nearest][1])) nearest = j;
          }
          actual[1] = seen[nearest][1] >= 0.0 ? -0.5 : 0.5;  // an obstacle on the left: turn right
        }
        return true;
      }
    }
    if (!commanded && v == 0.0) break;
  }
  return false;
}

double NomadPlant::vetoed_reward(int b, std::span<const double> proposed, const StepResult& executed) const {
  const double T = clamp1(proposed[0]), R = clamp1(proposed[1]);
  if (b == kWander) return wander_base_ + wander_action_terms(T, R);
  return servo_valid_ ? servo_base_ + servo_action_terms(T, R) : executed.reward;
}

std::optional<ImagePoint> NomadPlant::target_image() const noexcept {
  if (target_ < 0) return std::nullopt;
  const Circle& b = world_.obstacles()[static_cast<std::size_t>(target_)].circle;
  return camera_.project(pose_, b.x, b.y, b.r);
}

double NomadPlant::goal_error() const noexcept {
  const auto p = target_image();
  if (!p) return std::numeric_limits<double>::infinity();
  return std::hypot(p->u - options_.goal.u, p->v - options_.goal.v);
}

namespace {

// Pending commands (DelayedPlant) follow a behaviour's observation in (T, R) pairs.
void mirror_pending(std::span<double> v, std::size_t observed) noexcept {
  for (std::size_t i = observed + 1; i < v.size(); i += 2) v[i] = -v[i];
}

}  // namespace

void nomad_wander_mirror(MutableExperience& e) noexcept {
  for (auto* x : {&e.state, &e.next_state}) {
    std::span<double>& v = *x;
    for (int r = 0; r < kCarpetRows; ++r) {
      std::reverse(v.begin() + r * kCarpetCols, v.begin() + (r + 1) * kCarpetCols);
    }
    v[kCarpetCells + 1] = -v[kCarpetCells + 1];
    mirror_pending(v, kWanderStateSize);
  }
  e.action[1] = -e.action[1];
}

void nomad_servo_mirror(MutableExperience& e) noexcept {
  for (auto* x : {&e.state, &e.next_state}) {
    std::span<double>& v = *x;
    v[0] = -v[0];
    v[2] = -v[2];
    v[5] = -v[5];
    mirror_pending(v, kServoStateSize);
  }
  e.action[1] = -e.action[1];
}

void WanderBaseline::act(std::span<const double> state, std::span<double> action) {
  // Held still by a veto while commanding forward: turn away for a while.
  const double t = state[kCarpetCells];
  held_ = previous_forward_ > 0.1 && std::abs(t) < 0.02 ? held_ + 1 : 0;
  if (held_ >= 3) escape_ = 10, held_ = 0;
  if (escape_ > 0) {
    --escape_;
    action[0] = 0.0;
    action[1] = 0.6;
    previous_forward_ = 0.0;
    return;
  }
  // Fig 6.7: the longest uninterrupted vertical strip of carpet, counted from the bottom row up.
  int best = -1, best_run = 0;
  for (int c = 0; c < kCarpetCols; ++c) {
    int run = 0;
    for (int r = kCarpetRows - 1; r >= 0 && state[static_cast<std::size_t>(r * kCarpetCols + c)] < non_carpet_; --r) ++run;
    const bool nearer_centre = best >= 0 && std::abs(c - 3) < std::abs(best - 3);
    if (run > best_run || (run == best_run && run > 0 && nearer_centre)) best = c, best_run = run;
  }
  if (best_run == 0) {  // no carpet: rotate
    action[0] = 0.0;
    action[1] = 0.6;
  } else {
    action[0] = 0.15 + 0.6 * best_run / kCarpetRows;  // forward, faster along a longer strip
    action[1] = 0.8 * (3 - best) / 3.0;               // toward it (column 0 is on the left)
  }
  previous_forward_ = action[0];
}

ServoBaseline::ServoBaseline(const NomadOptions& options, double gain)
    : options_(options), camera_(options.camera), gain_(gain) {
  if (const std::string problem = options.validate(); !problem.empty()) throw std::invalid_argument(problem);
}

void ServoBaseline::act(std::span<const double> state, std::span<double> action) {
  // The target and goal on the floor (targets rest near floor level, 6.5), in the robot's frame.
  const double z = 0.1;
  const Pose robot{};
  const auto p = camera_.on_plane(robot, {state[0] + options_.goal.u, state[1] + options_.goal.v}, z);
  const auto g = camera_.on_plane(robot, options_.goal, z);
  if (!p || !g || (*p)[0] < 0.05) {
    action[0] = 0.0;
    action[1] = 0.0;
    return;
  }
  // A point p in the robot's frame moves as dp/dt = (-v + w p_y, -w p_x); ask for dp/dt = -gain (p - g).
  const double ex = (*p)[0] - (*g)[0], ey = (*p)[1] - (*g)[1];
  const double w = gain_ * ey / (*p)[0];
  const double v = w * (*p)[1] + gain_ * ex;
  action[0] = clamp1(v / options_.max_translation);
  action[1] = clamp1(w / options_.max_rotation);
}

}  // namespace wirefit::sim
