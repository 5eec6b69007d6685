#include "wirefit/sim/hydra.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "motion.hpp"

namespace wirefit::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kGravity = 9.81;
constexpr double kString = 1.6;     // m, §7.5.5
constexpr double kDistance = 0.64;  // m from the cameras to the target at rest, §7.5.5

using Vec = std::array<double, 3>;

Vec add(const Vec& a, const Vec& b, double s = 1.0) { return {a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]}; }
Vec scale(const Vec& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double dot(const Vec& a, const Vec& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }


struct CameraFrame {
  Vec centre, forward, left, up;
};

// Helmholtz arrangement (7.3): pan about the vertical, then tilt (common
// elevation), then each camera's verge about the tilted platform's vertical.
CameraFrame camera_frame(const HydraOptions& o, const std::array<double, 4>& a, int camera) {
  const double p = a[0], t = a[1], v = a[camera == 0 ? 2 : 3];
  const Vec f_pt{std::cos(t) * std::cos(p), std::cos(t) * std::sin(p), std::sin(t)};
  const Vec l_pt{-std::sin(p), std::cos(p), 0.0};
  const Vec u_pt{-std::sin(t) * std::cos(p), -std::sin(t) * std::sin(p), std::cos(t)};
  const Vec origin = scale(l_pt, camera == 0 ? o.baseline / 2 : -o.baseline / 2);
  CameraFrame c;
  c.forward = add(scale(f_pt, std::cos(v)), l_pt, std::sin(v));
  c.left = add(scale(f_pt, -std::sin(v)), l_pt, std::cos(v));
  c.up = u_pt;
  if (camera == 1 && o.tilt_mismatch != 0.0) {  // the right camera's mounting tilted against the left's
    const double d = o.tilt_mismatch;
    const Vec f = c.forward, u = c.up;
    c.forward = add(scale(f, std::cos(d)), u, std::sin(d));
    c.up = add(scale(f, -std::sin(d)), u, std::cos(d));
  }
  c.centre = add(origin, c.forward, o.parallax);  // the optical centre off the verge axis (7.3)
  return c;
}

double focal(const HydraOptions& o) { return (o.width / 2.0) / std::tan(o.hfov / 2.0); }

int joint_index(const std::string& w) {
  if (w == "pan" || w == "p") return 0;
  if (w == "tilt" || w == "t") return 1;
  if (w == "left-verge" || w == "lv") return 2;
  if (w == "right-verge" || w == "rv") return 3;
  return -1;
}
int axis_index(const std::string& w) {
  if (w == "left-x" || w == "lx") return 0;
  if (w == "left-y" || w == "ly") return 1;
  if (w == "right-x" || w == "rx") return 2;
  if (w == "right-y" || w == "ry") return 3;
  return -1;
}
constexpr const char* kJointNames[4] = {"pan", "tilt", "left-verge", "right-verge"};
constexpr const char* kAxisNames[4] = {"left-x", "left-y", "right-x", "right-y"};

}  // namespace

int HydraConfig::joint_count() const noexcept { return static_cast<int>(std::count(joints.begin(), joints.end(), true)); }
int HydraConfig::axis_count() const noexcept { return static_cast<int>(std::count(axes.begin(), axes.end(), true)); }

std::string HydraConfig::name() const {
  auto list = [](const std::array<bool, 4>& included, const char* const (&names)[4]) {
    std::string out;
    for (std::size_t i = 0; i < 4; ++i) {
      if (!included[i]) continue;
      if (!out.empty()) out.push_back(',');
      out.append(names[i]);
    }
    return out;
  };
  const std::string axes_list = list(axes, kAxisNames);
  return list(joints, kJointNames) + "/" + (axes_list.empty() ? std::string("none") : axes_list);
}

std::string HydraConfig::parse(const std::string& text, HydraConfig& out) {
  const auto slash = text.find('/');
  if (slash == std::string::npos || text.find('/', slash + 1) != std::string::npos) {
    return "--hydra-config '" + text + "' must be JOINTS/AXES, e.g. right-verge/right-x or all/all";
  }
  HydraConfig c;
  c.joints.fill(false);
  c.axes.fill(false);
  auto read = [&](const std::string& list, bool joints) -> std::string {
    if (list == "all") {
      (joints ? c.joints : c.axes).fill(true);
      return {};
    }
    if (list == "none" && !joints) return {};
    std::stringstream in(list);
    for (std::string w; std::getline(in, w, ',');) {
      const int i = joints ? joint_index(w) : axis_index(w);
      if (i < 0) {
        return joints ? "unknown joint '" + w + "' (pan, tilt, left-verge or lv, right-verge or rv, all)"
                      : "unknown image axis '" + w + "' (left-x or lx, left-y or ly, right-x or rx, right-y or ry, all, none)";
      }
      auto& flag = (joints ? c.joints : c.axes)[static_cast<std::size_t>(i)];
      if (flag) return "'" + w + "' is named twice";
      flag = true;
    }
    return {};
  };
  if (auto e = read(text.substr(0, slash), true); !e.empty()) return "--hydra-config: " + e;
  if (auto e = read(text.substr(slash + 1), false); !e.empty()) return "--hydra-config: " + e;
  if (c.joint_count() == 0) return "--hydra-config: at least one joint is needed (the joints are the actions)";
  out = c;
  return {};
}

const char* hydra_target_name(HydraTarget t) noexcept {
  switch (t) {
    case HydraTarget::static_steps: return "static";
    case HydraTarget::swing: return "swing";
    case HydraTarget::elastic: return "elastic";
    case HydraTarget::apparatus: return "apparatus";
    case HydraTarget::apparatus_static: return "apparatus-static";
  }
  return "?";
}

bool parse_hydra_target(const std::string& text, HydraTarget& out) noexcept {
  for (HydraTarget t : {HydraTarget::static_steps, HydraTarget::swing, HydraTarget::elastic, HydraTarget::apparatus,
                        HydraTarget::apparatus_static}) {
    if (text == hydra_target_name(t)) {
      out = t;
      return true;
    }
  }
  return false;
}

std::string HydraOptions::validate() const {
  if (config.joint_count() < 1) return "at least one joint is needed";
  if (!(baseline > 0.0 && baseline < 1.0)) return "the baseline must be in (0, 1) m";
  for (int j = 0; j < 4; ++j) {
    const auto i = static_cast<std::size_t>(j);
    if (!(max_velocity[i] > 0.0 && max_acceleration[i] > 0.0 && limit[i] > limit_margin && limit[i] < 1.5)) {
      return "joint speeds and accelerations must be positive, limits in (margin, 1.5) rad";
    }
  }
  if (!(std::abs(parallax) <= 0.1)) return "--parallax must be within 0.1 m";
  if (!(std::abs(tilt_mismatch) <= 0.1)) return "--tilt-mismatch must be within 0.1 rad";
  if (!(hfov > 0.05 && hfov < 1.5) || width < 16 || height < 16) return "a camera needs a field of view and pixels";
  if (!(pixel_noise >= 0.0 && blur_speed > 0.0)) return "--pixel-noise >= 0 and --blur-speed > 0";
  if (!(swing_amplitude > 0.0 && swing_amplitude <= 0.5)) return "--swing-amplitude must be in (0, 0.5] rad";
  if (frames_per_action < 1 || actuation_frames < 0 || actuation_frames >= frames_per_action) {
    return "--actuation-frames must be in [0, frames per action)";
  }
  if (!(smooth_weight >= 0.0 && velocity_weight >= 0.0 && velocity_scale > 0.0)) return "reward weights must be >= 0";
  return {};
}

HydraPlant::HydraPlant(const HydraOptions& options) : options_(options) {
  if (const std::string problem = options_.validate(); !problem.empty()) throw std::invalid_argument(problem);
  state_.assign(static_cast<std::size_t>(options_.config.state_size()), 0.0);
  reset(1);
}

std::optional<std::array<double, 2>> HydraPlant::project(const HydraOptions& o, const std::array<double, 4>& angles,
                                                         int camera, const std::array<double, 3>& p) noexcept {
  const CameraFrame c = camera_frame(o, angles, camera);
  const Vec q = add(p, c.centre, -1.0);
  const double depth = dot(q, c.forward);
  if (depth <= 1e-6) return std::nullopt;
  const double f = focal(o);
  return std::array<double, 2>{-f * dot(q, c.left) / depth, -f * dot(q, c.up) / depth};
}

std::optional<std::array<double, 2>> HydraPlant::image(int camera) const noexcept {
  return project(options_, angle_, camera, scene_.position);
}

double HydraPlant::target_bearing(int camera) const noexcept {
  const double y0 = camera == 0 ? options_.baseline / 2 : -options_.baseline / 2;
  return std::atan2(scene_.position[1] - y0, scene_.position[0]);
}

std::array<double, 3> HydraPlant::fixation_point() const noexcept {
  // Where the optical axes of the two cameras pass closest, if in front; else 0.8 m along their mean direction.
  const CameraFrame l = camera_frame(options_, angle_, 0), r = camera_frame(options_, angle_, 1);
  const Vec w = add(l.centre, r.centre, -1.0);
  const double b = dot(l.forward, r.forward), d = dot(l.forward, w), e = dot(r.forward, w);
  const double denom = 1.0 - b * b;
  if (denom > 1e-9) {
    const double s = (b * e - d) / denom, t = (e - b * d) / denom;
    if (s > 0.3 && s < 2.0 && t > 0.3 && t < 2.0) {
      return scale(add(add(l.centre, l.forward, s), add(r.centre, r.forward, t)), 0.5);
    }
  }
  const Vec mid = scale(add(l.centre, r.centre), 0.5), dir = add(l.forward, r.forward);
  return add(mid, dir, 0.8 / std::sqrt(std::max(1e-12, dot(dir, dir))));
}

bool HydraPlant::in_view(const std::array<double, 3>& p, double fraction) const noexcept {
  for (int k = 0; k < 2; ++k) {
    if (!options_.config.uses_camera(k)) continue;
    const auto img = project(options_, angle_, k, p);
    if (!img || std::abs((*img)[0]) >= fraction * options_.width / 2.0 ||
        std::abs((*img)[1]) >= fraction * options_.height / 2.0) {
      return false;
    }
  }
  return true;
}

std::optional<std::array<double, 3>> HydraPlant::common_view_point() const noexcept {
  // The fixation point, else a point on the bisector of the optical axes at a reachable depth.
  if (const Vec at = fixation_point(); in_view(at, 0.9)) return at;
  const CameraFrame l = camera_frame(options_, angle_, 0), r = camera_frame(options_, angle_, 1);
  const Vec mid = scale(add(l.centre, r.centre), 0.5), dir = add(l.forward, r.forward);
  const double norm = std::sqrt(std::max(1e-12, dot(dir, dir)));
  for (double depth : {0.5, 0.35, 0.25, 1.2, 2.0}) {
    if (const Vec p = add(mid, dir, depth / norm); in_view(p, 0.9)) return p;
  }
  return std::nullopt;
}

std::array<double, 3> HydraPlant::pendulum_point(double phi) const noexcept {
  return {kDistance, rest_lateral() + kString * std::sin(phi), kString * (1.0 - std::cos(phi))};
}

std::optional<double> HydraPlant::binocular_swing_angle() const noexcept {
  std::optional<double> best;
  double best_offset = 0.0;
  for (int i = -60; i <= 60; ++i) {
    const double phi = 0.005 * i;
    const Vec p = pendulum_point(phi);
    if (!in_view(p, 0.9)) continue;
    double offset = 0.0;  // the larger horizontal offset from an image centre
    for (int k = 0; k < 2; ++k) offset = std::max(offset, std::abs((*project(options_, angle_, k, p))[0]));
    if (!best || offset < best_offset) best = phi, best_offset = offset;
  }
  return best;
}

void HydraPlant::recentre() {
  // The experimenter returns the head to its rest pose: no point is in view of both cameras (7.6).
  angle_ = {0.0, 0.0, -options_.rest_verge, options_.rest_verge};
  velocity_ = command_ = applied_ = {};
  ++recentred_;
}

void HydraPlant::place_static_target() {
  // A new target where the camera can see it (7.5.1: "positioned manually so that it was visible").
  if (options_.config.uses_camera(0) && options_.config.uses_camera(1)) {
    // Binocular: near a point both cameras see; the head is recentred when there is none.
    std::optional<Vec> at = common_view_point();
    if (!at) {
      recentre();
      at = common_view_point();
    }
    const bool vertical = options_.config.axes[1] || options_.config.axes[3];
    const Vec offset{0.0, rng_.uniform(-0.06, 0.06), vertical ? rng_.uniform(-0.04, 0.04) : 0.0};
    const Vec p = add(*at, offset);
    scene_.position = in_view(p, 0.9) ? p : *at;
    ++targets_shown_;
    return;
  }
  const int camera = options_.config.uses_camera(1) || !options_.config.uses_camera(0) ? 1 : 0;
  const bool vertical = options_.config.axes[1] || options_.config.axes[3];
  const CameraFrame c = camera_frame(options_, angle_, camera);
  const double f = focal(options_);
  for (int attempt = 0; attempt < 50; ++attempt) {
    const double u = rng_.uniform(-0.8, 0.8) * options_.width / 2.0;
    const double v = (vertical ? rng_.uniform(-0.8, 0.8) : rng_.uniform(-0.1, 0.1)) * options_.height / 2.0;
    const Vec dir = add(add(c.forward, c.left, -u / f), c.up, -v / f);
    const double distance = rng_.uniform(0.5, 0.9);
    const Vec p = add(c.centre, dir, distance / std::sqrt(dot(dir, dir)));
    if (in_view(p, 0.9) || attempt == 49) {
      scene_.position = p;
      break;
    }
  }
  ++targets_shown_;
}

void HydraPlant::reset(std::uint64_t seed) {
  rng_.reseed(seed);
  angle_ = {0.0, 0.0, -options_.rest_verge, options_.rest_verge};  // facing forward, slightly verged (7.5.1)
  velocity_ = command_ = applied_ = {};
  scene_ = HydraScene{};
  blur_losses_ = targets_shown_ = interventions_ = recentred_ = 0;
  seen_valid_ = previous_valid_ = {false, false};
  start_target();
  track();
  previous_seen_ = seen_;
  previous_valid_ = seen_valid_;
  compose();
}

double HydraPlant::rest_lateral() const noexcept {
  // The apparatus hangs in front of the camera in use, or between the cameras when both are.
  const bool left = options_.config.uses_camera(0), right = options_.config.uses_camera(1);
  if (left == right) return 0.0;
  return left ? options_.baseline / 2 : -options_.baseline / 2;
}

void HydraPlant::bring_into_view() {
  ++interventions_;
  if (options_.target == HydraTarget::static_steps || options_.target == HydraTarget::elastic ||
      options_.target == HydraTarget::apparatus_static) {
    place_static_target();
    if (options_.target == HydraTarget::elastic) {
      // The experimenter carries the elastic's top: the weight hangs still where the cameras look.
      elastic_rest_ = scene_.position;
      elastic_v_ = {};
    }
    if (options_.target == HydraTarget::apparatus_static) current_ = static_cast<int>(rng_.below(3));
  } else {
    // Hold the weight where the camera looks, and let it go (7.5.1: the target is moved back into
    // view), however far that is from the rest point.
    if (options_.config.uses_camera(0) && options_.config.uses_camera(1)) {
      // Both cameras: where on its arc both see it, nearest their image centres; a head that sees no
      // point of the arc (tilted away, or pointing apart) is returned to its rest pose first.
      std::optional<double> at = binocular_swing_angle();
      if (!at) {
        recentre();
        at = binocular_swing_angle();
      }
      phi_ = at.value_or(0.0);
    } else {
      const int camera = options_.config.uses_camera(0) ? 0 : 1;
      const double gaze = angle_[0] + angle_[camera == 0 ? 2 : 3];
      const double lateral = kDistance * std::tan(gaze) + (camera == 0 ? options_.baseline / 2 : -options_.baseline / 2);
      phi_ = std::asin(std::clamp((lateral - rest_lateral()) / kString, -0.5, 0.5));
    }
    phi_dot_ = 0.0;
    if (options_.target == HydraTarget::apparatus) current_ = -1;
    move_target(0.0);
    if (options_.config.uses_camera(0) && options_.config.uses_camera(1) && !in_view(scene_.position, 1.0)) {
      // The weight hangs at head height: a head tilted or turned away from every place it can hang is
      // returned to its rest pose, and the weight held in front of it.
      recentre();
      phi_ = 0.0;
      move_target(0.0);
    }
  }
  scene_.covered = false;
  until_change_ = rng_.uniform(2.0, 4.0);
  track();
  compose();
}

void HydraPlant::set_target(HydraTarget target) {
  options_.target = target;
  start_target();
  track();
  compose();
}

void HydraPlant::start_target() {
  const double amplitude = rng_.uniform(0.55 * options_.swing_amplitude, options_.swing_amplitude);
  phi_ = amplitude * std::sin(rng_.uniform(0.0, 2.0 * kPi));
  phi_dot_ = (rng_.uniform() < 0.5 ? -1.0 : 1.0) *
             std::sqrt(std::max(0.0, 2.0 * kGravity / kString * (std::cos(phi_) - std::cos(amplitude))));
  elastic_v_ = {};
  until_change_ = rng_.uniform(2.0, 4.0);
  cover_left_ = 0.0;
  scene_.covered = false;
  for (int i = 0; i < 3; ++i) {
    board_[static_cast<std::size_t>(i)] = {kDistance + 0.1, rest_lateral() - 0.1 + 0.1 * i, -0.08};
  }
  current_ = options_.target == HydraTarget::apparatus_static ? 0 : -1;
  switch (options_.target) {
    case HydraTarget::static_steps: place_static_target(); break;
    case HydraTarget::elastic:
      elastic_rest_ = {0.8, rest_lateral(), 0.0};
      scene_.position = {0.8 + rng_.uniform(-0.05, 0.05), rest_lateral() + rng_.uniform(-0.05, 0.05),
                         rng_.uniform(-0.03, 0.03)};
      break;
    default: move_target(0.0); break;
  }
}

void HydraPlant::move_target(double dt) {
  const HydraTarget mode = options_.target;
  if (mode == HydraTarget::static_steps) {
    if (scene_.covered) {
      cover_left_ -= dt;
      if (cover_left_ <= 0.0) {  // revealed somewhere else
        place_static_target();
        scene_.covered = false;
        until_change_ = rng_.uniform(2.0, 4.0);
      }
    } else if ((until_change_ -= dt) <= 0.0) {
      scene_.covered = true;  // covered, to be moved (7.5.1)
      cover_left_ = 0.3;
    }
    return;
  }
  if (mode == HydraTarget::elastic) {
    // A weight on elastic: springy three-dimensional motion about its rest point, kicked now and then.
    const Vec& rest = elastic_rest_;
    const double k = std::pow(2.0 * kPi * 0.7, 2.0), c = 0.4;
    for (int i = 0; i < 3; ++i) {
      const auto a = static_cast<std::size_t>(i);
      elastic_v_[a] += (-k * (scene_.position[a] - rest[a]) - c * elastic_v_[a]) * dt;
      scene_.position[a] += elastic_v_[a] * dt;
    }
    if ((until_change_ -= dt) <= 0.0) {
      for (double& v : elastic_v_) v += 0.25 * rng_.normal();
      until_change_ = rng_.uniform(1.5, 3.5);
    }
    return;
  }
  // The pendulum (swing, apparatus): phi'' = -(g/l) sin(phi), lightly damped,
  // swung again by hand when it has nearly stopped.
  phi_dot_ += (-kGravity / kString * std::sin(phi_) - 0.02 * phi_dot_) * dt;
  phi_ += phi_dot_ * dt;
  const double energy_amplitude = std::acos(std::clamp(std::cos(phi_) - phi_dot_ * phi_dot_ * kString / (2.0 * kGravity), -1.0, 1.0));
  if (energy_amplitude < 0.07 && std::abs(phi_) < 0.02) {
    const double amplitude = rng_.uniform(0.55 * options_.swing_amplitude, options_.swing_amplitude);
    phi_dot_ = (rng_.uniform() < 0.5 ? -1.0 : 1.0) * std::sqrt(2.0 * kGravity / kString * (1.0 - std::cos(amplitude)));
  }
  const Vec weight = pendulum_point(phi_);
  if (mode == HydraTarget::swing) {
    scene_.position = weight;
    scene_.covered = false;
    return;
  }
  // The training apparatus (7.5.2): the cylinder below the weight hides the board's targets one by one.
  std::array<bool, 3> hidden{};
  for (int i = 0; i < 3; ++i) {
    hidden[static_cast<std::size_t>(i)] = std::abs(weight[1] - board_[static_cast<std::size_t>(i)][1]) < 0.03;
  }
  const bool weight_usable = mode == HydraTarget::apparatus;  // apparatus-static: the weight is covered
  const bool lost = current_ < 0 ? !weight_usable : hidden[static_cast<std::size_t>(current_)];
  if (lost) {
    // Search the whole view for the best match: as good as a random pick among what is visible.
    std::vector<int> candidates;
    if (weight_usable) candidates.push_back(-1);
    for (int i = 0; i < 3; ++i) {
      if (!hidden[static_cast<std::size_t>(i)]) candidates.push_back(i);
    }
    if (!candidates.empty()) current_ = candidates[rng_.below(candidates.size())], ++targets_shown_;
  }
  scene_.position = current_ < 0 ? weight : board_[static_cast<std::size_t>(current_)];
  scene_.covered = current_ >= 0 && hidden[static_cast<std::size_t>(current_)];
}

void HydraPlant::track() noexcept {
  const double hw = options_.width / 2.0, hh = options_.height / 2.0, dt = options_.frame_period;
  for (int k = 0; k < 2; ++k) {
    const auto c = static_cast<std::size_t>(k);
    const auto img = image(k);
    bool ok = img && !scene_.covered && std::abs((*img)[0]) <= hw && std::abs((*img)[1]) <= hh;
    if (ok && seen_valid_[c]) {
      // Motion blur (7.5.4): a target sweeping across the image faster than the tracker can follow is lost.
      const double speed = std::hypot((*img)[0] - seen_[c][0], (*img)[1] - seen_[c][1]) / dt;
      if (speed > options_.blur_speed) {
        ok = false;
        if (options_.config.uses_camera(k)) ++blur_losses_;
      }
    }
    previous_seen_[c] = seen_[c];
    previous_valid_[c] = seen_valid_[c];
    seen_valid_[c] = ok;
    if (ok) {
      seen_[c] = {(*img)[0] + options_.pixel_noise * rng_.normal(), (*img)[1] + options_.pixel_noise * rng_.normal()};
    }
  }
  tracked_ = true;
  for (int k = 0; k < 2; ++k) {
    if (options_.config.uses_camera(k) && !seen_valid_[static_cast<std::size_t>(k)]) tracked_ = false;
  }
}

void HydraPlant::frame() {
  const double dt = options_.frame_period;
  for (int j = 0; j < 4; ++j) {
    const auto i = static_cast<std::size_t>(j);
    double desired = applied_[i] * options_.max_velocity[i];
    // Near a limit the joint slows, and it stops at the limit (7.4.1: "the joint behaves differently at the extremes").
    const double room = desired > 0 ? options_.limit[i] - angle_[i] : angle_[i] + options_.limit[i];
    if (room < options_.limit_margin) desired *= std::max(0.0, room / options_.limit_margin);
    velocity_[i] = approach(velocity_[i], desired, options_.max_acceleration[i] * dt);
    angle_[i] += velocity_[i] * dt;
    if (std::abs(angle_[i]) > options_.limit[i]) {
      angle_[i] = std::copysign(options_.limit[i], angle_[i]);
      velocity_[i] = 0.0;
    }
  }
  move_target(dt);
  track();
}

void HydraPlant::compose() {
  std::size_t s = 0;
  double reward = 0.0;
  for (int j = 0; j < 4; ++j) {
    const auto i = static_cast<std::size_t>(j);
    if (!options_.config.joints[i]) continue;
    state_[s++] = angle_[i] / options_.limit[i];
    state_[s++] = command_[i];  // "a copy of the last velocity command sent; it is not measured" (7.4.1)
  }
  const double fps = 1.0 / options_.frame_period;
  for (int a = 0; a < 4; ++a) {
    if (!options_.config.axes[static_cast<std::size_t>(a)]) continue;
    const auto camera = static_cast<std::size_t>(a / 2), axis = static_cast<std::size_t>(a % 2);
    const double half = axis == 0 ? options_.width / 2.0 : options_.height / 2.0;
    // Each camera tracks on its own (7.4.1): its axes follow its tracker while it has the target, and
    // hold the last position it reported while it has not; the state is valid when every included
    // camera has it.
    if (seen_valid_[camera]) {
      const double error = seen_[camera][axis] / half;
      // From the target's position in two consecutive frames (7.4.1).
      const double velocity = previous_valid_[camera]
                                  ? (seen_[camera][axis] - previous_seen_[camera][axis]) * fps / options_.velocity_scale
                                  : 0.0;
      state_[s] = error;
      state_[s + 1] = velocity;
      reward += -std::abs(error) - options_.velocity_weight * std::abs(velocity);  // Fig 7.6
    }
    s += 2;
  }
  reward_base_ = reward;
}

StepResult HydraPlant::step(std::span<const double> action) {
  const bool was_tracked = tracked_;
  const std::array<double, 4> before = command_;
  std::size_t k = 0;
  for (int j = 0; j < 4; ++j) {
    if (options_.config.joints[static_cast<std::size_t>(j)]) command_[static_cast<std::size_t>(j)] = std::clamp(action[k++], -1.0, 1.0);
  }
  for (int f = 0; f < options_.frames_per_action; ++f) {
    if (f == options_.actuation_frames) applied_ = command_;
    frame();
  }
  compose();
  StepResult r;
  r.reward = reward_base_;
  for (int j = 0; j < 4; ++j) {
    const auto i = static_cast<std::size_t>(j);
    if (options_.config.joints[i]) r.reward -= options_.smooth_weight * std::abs(before[i] - command_[i]);  // Fig 7.6
  }
  r.irrelevant = was_tracked && !tracked_;  // the target was lost, covered or blurred: not learned across (5.1)
  return r;
}

void HydraBaseline::act(std::span<const double> state, std::span<double> action) {
  // Where each included axis's (error, velocity) pair sits in the state.
  std::array<int, 4> at{-1, -1, -1, -1};
  int s = 2 * config_.joint_count();
  for (int a = 0; a < 4; ++a) {
    if (config_.axes[static_cast<std::size_t>(a)]) at[static_cast<std::size_t>(a)] = s, s += 2;
  }
  auto pd = [&](std::initializer_list<int> axes) {
    double u = 0.0;
    int n = 0;
    for (int a : axes) {
      const int i = at[static_cast<std::size_t>(a)];
      if (i < 0) continue;
      u += -kp_ * state[static_cast<std::size_t>(i)] - kd_ * state[static_cast<std::size_t>(i) + 1];
      ++n;
    }
    return n > 0 ? u / n : 0.0;
  };
  std::size_t k = 0;
  for (int j = 0; j < 4; ++j) {
    if (!config_.joints[static_cast<std::size_t>(j)]) continue;
    double u = 0.0;
    switch (j) {
      case 0: u = 0.5 * pd({0, 2}); break;  // pan: the cameras' mean x error, at half gain beside the verges
      // tilt: the mean y error (image y is down, tilt up); y is normalised by the half height, x by the
      // half width, so height/width gives tilt the verges' rad/s per radian of error.
      case 1: u = aspect_ * pd({1, 3}); break;
      case 2: u = pd({0}); break;           // left verge: left x
      case 3: u = pd({2}); break;           // right verge: right x
    }
    action[k++] = std::clamp(u / speed_, -1.0, 1.0);
  }
}

Delays hydra_delays(const HydraConfig& config, int camera_actions) {
  Delays d;
  d.sensing = camera_actions;
  d.pending_commands_in_state = false;
  if (camera_actions > 0 && config.joint_count() > 0) {
    d.faster = {SensorDelay{0, 0, 2 * config.joint_count(), 0}};  // the joint encoders are read without the camera's lag
  }
  return d;
}

}  // namespace wirefit::sim
