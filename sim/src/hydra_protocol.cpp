#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>

#include "wirefit/sim/hydra.hpp"

namespace wirefit::sim {
namespace {

/// The camera and image axis the protocol scores: the first included x axis
/// (right camera first), else the first included y axis.
struct Primary {
  int camera = 1, axis = 0;
};
Primary primary_axis(const HydraConfig& c) {
  if (c.axes[2]) return {1, 0};
  if (c.axes[0]) return {0, 0};
  if (c.axes[3]) return {1, 1};
  if (c.axes[1]) return {0, 1};
  return {1, 0};
}

/// The lag (in steps, 0 to max_lag) at which the gaze best follows the
/// target's bearing: the peak of their normalised cross-correlation, refined
/// between steps by the parabola through the peak and its neighbours; -1 when
/// the series are too short.
double pursuit_lag(const std::vector<double>& bearing, const std::vector<double>& gaze, int max_lag) {
  const std::size_t n = std::min(bearing.size(), gaze.size());
  if (n < static_cast<std::size_t>(2 * max_lag + 2)) return -1.0;
  std::vector<double> corr(static_cast<std::size_t>(max_lag) + 1);
  for (int lag = 0; lag <= max_lag; ++lag) {
    const auto l = static_cast<std::size_t>(lag);
    const double mb = mean_of(bearing, 0, n - l), mg = mean_of(gaze, l, n);
    double sbg = 0.0, sbb = 0.0, sgg = 0.0;
    for (std::size_t t = l; t < n; ++t) {
      const double b = bearing[t - l] - mb, g = gaze[t] - mg;
      sbg += b * g;
      sbb += b * b;
      sgg += g * g;
    }
    corr[l] = sbg / std::sqrt(std::max(1e-300, sbb * sgg));
  }
  const auto best = static_cast<std::size_t>(std::max_element(corr.begin(), corr.end()) - corr.begin());
  if (best == 0 || best == corr.size() - 1) return static_cast<double>(best);
  const double a = corr[best - 1], b = corr[best], c = corr[best + 1], curvature = a - 2.0 * b + c;
  return static_cast<double>(best) + (curvature < 0.0 ? 0.5 * (a - c) / curvature : 0.0);
}

/// The median, or -1 when there is nothing (no target settled, say).
double median_or_none(const std::vector<double>& v) { return v.empty() ? -1.0 : median(v); }

}  // namespace

int HydraProtocol::block_actions() const noexcept {
  return static_cast<int>(std::lround(10.0 / plant.control_period()));
}

int HydraProtocol::units() const noexcept {
  const int block = block_actions();
  return static_cast<int>((train_actions + block - 1) / block) + 2;
}

std::string HydraProtocol::validate() const {
  if (auto e = plant.validate(); !e.empty()) return e;
  if (train_actions < 0) return "--train-actions must be >= 0";
  if (!(evaluate_seconds >= 2.0 && evaluate_seconds <= 36000.0)) return "--evaluate-seconds must be in [2, 36000]";
  if (!(settle_pixels > 0.0)) return "--settle-pixels must be positive";
  return delays.validate();
}

RunResult run_hydra_protocol(Controller& controller, const HydraProtocol& protocol, std::uint64_t seed,
                             const Progress& progress, const Trace& trace) {
  HydraOptions options = protocol.plant;
  options.target = protocol.train;
  HydraPlant plant(options);
  DelayedPlant robot(plant, protocol.delays);
  robot.reset(seed);
  ControlLoop loop(robot, controller, protocol.realtime);
  const double period = plant.control_period();
  const Primary primary = primary_axis(options.config);
  const int verge = primary.camera == 0 ? 2 : 3;
  const int block = protocol.block_actions();
  const long evaluation_steps = std::lround(protocol.evaluate_seconds / period);
  const int units = protocol.units();
  RunResult run;
  // The true image error of the scored axis, in pixels; nan when the target is not in view.
  auto error = [&]() {
    const auto img = plant.image(primary.camera);
    const double half = primary.axis == 0 ? options.width / 2.0 : options.height / 2.0;
    if (!img || plant.scene().covered || std::abs((*img)[0]) > options.width / 2.0 ||
        std::abs((*img)[1]) > options.height / 2.0) {
      return std::numeric_limits<double>::quiet_NaN();
    }
    return std::clamp((*img)[static_cast<std::size_t>(primary.axis)], -half, half);
  };
  long step_count = 0, out_of_view = 0;
  const long recover_after = std::max(1L, std::lround(protocol.recover_seconds / period));
  // Out of view of a camera in use for too long (not merely covered), the target is put back where the
  // cameras look.
  auto recover = [&]() {
    out_of_view = !plant.scene().covered && !plant.target_in_view() ? out_of_view + 1 : 0;
    if (out_of_view >= recover_after) {
      plant.bring_into_view();
      robot.restart();
      out_of_view = 0;
    }
  };
  auto row = [&](int phase, double e) {
    if (!trace) return;
    const auto& a = plant.joints();
    const auto& u = plant.commands();
    const auto img = plant.image(primary.camera);
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> r{static_cast<double>(phase), static_cast<double>(step_count), static_cast<double>(step_count) * period, e,
                          img ? (*img)[1 - primary.axis] : nan,
                          plant.target_bearing(primary.camera), a[0], a[1], a[2], a[3], u[0], u[1], u[2], u[3],
                          plant.state_valid() ? 1.0 : 0.0};
    for (int camera = 0; camera < 2; ++camera) {  // the target in both cameras, whether in use or not
      const auto p = plant.image(camera);
      const bool framed = p && std::abs((*p)[0]) <= options.width / 2.0 && std::abs((*p)[1]) <= options.height / 2.0;
      r.push_back(framed ? (*p)[0] : nan);
      r.push_back(framed ? (*p)[1] : nan);
    }
    trace(r);
  };
  // One control step of phase `phase` (0 training, 1 static, 2 swing): traced, the target put back in
  // view when it has been out of it too long; returns the scored axis's error (nan out of view).
  // Each joint's angle over both evaluations, for its standard deviation: the joints the controller uses.
  std::array<double, 4> angle_sum{}, angle_squares{};
  long evaluated = 0;
  auto advance = [&](int phase) {
    loop.step();
    ++step_count;
    if (phase > 0) {
      for (std::size_t j = 0; j < 4; ++j) {
        angle_sum[j] += plant.joints()[j];
        angle_squares[j] += plant.joints()[j] * plant.joints()[j];
      }
      ++evaluated;
    }
    const double e = error();
    row(phase, e);
    recover();
    return e;
  };
  // Training.
  double squares = 0.0;
  long counted = 0;
  for (long s = 0; s < protocol.train_actions; ++s) {
    const double e = advance(0);
    if (!std::isnan(e)) squares += e * e, ++counted;
    if ((s + 1) % block == 0 || s + 1 == protocol.train_actions) {
      run.series.push_back(counted > 0 ? std::sqrt(squares / static_cast<double>(counted)) : -1.0);
      squares = 0.0;
      counted = 0;
      if (progress) progress(static_cast<int>(run.series.size()), units);
    }
  }
  controller.set_evaluating(true);
  // Evaluation on static targets moved while covered: RMS error, settle time, steady-state error.
  plant.set_target(HydraTarget::static_steps);
  robot.restart();
  double static_squares = 0.0;
  long static_counted = 0;
  std::vector<double> settle_times, steady;
  std::deque<double> recent;  // |error| of the last second
  std::uint64_t shown = plant.targets_shown();
  long since_reveal = 0;
  int within = 0, targets = 1;  // the first is in view now
  bool settled = false, was_covered = false;
  const int hold = static_cast<int>(std::lround(0.5 / period));
  for (long s = 0; s < evaluation_steps; ++s) {
    const double e = advance(1);
    if (plant.targets_shown() != shown) {  // a new target was revealed
      shown = plant.targets_shown();
      since_reveal = 0;
      within = 0;
      settled = false;
      recent.clear();
      ++targets;
    }
    ++since_reveal;
    const bool covered = plant.scene().covered;
    if (covered && !was_covered && recent.size() >= static_cast<std::size_t>(hold)) {
      double sum = 0.0;
      for (double x : recent) sum += x;
      steady.push_back(sum / static_cast<double>(recent.size()));
    }
    was_covered = covered;
    if (std::isnan(e)) {
      within = 0;
      continue;
    }
    static_squares += e * e;
    ++static_counted;
    recent.push_back(std::abs(e));
    if (recent.size() > static_cast<std::size_t>(2 * hold)) recent.pop_front();
    within = std::abs(e) <= protocol.settle_pixels ? within + 1 : 0;
    if (!settled && within >= hold) {
      settled = true;
      settle_times.push_back(static_cast<double>(since_reveal - hold + 1) * period);
    }
  }
  if (progress) progress(units - 1, units);
  // Evaluation on the swinging target: RMS error and pursuit lag.
  plant.set_target(HydraTarget::swing);
  robot.restart();
  double swing_squares = 0.0;
  long swing_counted = 0, apart = 0;
  std::vector<double> bearing, gaze;
  for (long s = 0; s < evaluation_steps; ++s) {
    const double e = advance(2);
    const auto& a = plant.joints();
    bearing.push_back(plant.target_bearing(primary.camera));
    gaze.push_back(a[0] + a[static_cast<std::size_t>(verge)]);
    if (a[2] > a[3]) ++apart;  // the left camera turned further left than the right: they point apart
    if (std::isnan(e)) continue;
    swing_squares += e * e;
    ++swing_counted;
  }
  controller.set_evaluating(false);
  if (progress) progress(units, units);
  const double static_rms = static_counted > 0 ? std::sqrt(static_squares / static_cast<double>(static_counted)) : options.width / 2.0;
  const double swing_rms = swing_counted > 0 ? std::sqrt(swing_squares / static_cast<double>(swing_counted)) : options.width / 2.0;
  const double lag = pursuit_lag(bearing, gaze, static_cast<int>(std::lround(1.0 / period)));
  int joints_used = 0;
  for (std::size_t j = 0; j < 4; ++j) {
    if (!options.config.joints[j] || evaluated == 0) continue;
    const double mean = angle_sum[j] / static_cast<double>(evaluated);
    const double sd = std::sqrt(std::max(0.0, angle_squares[j] / static_cast<double>(evaluated) - mean * mean));
    if (sd >= protocol.joint_used_rad) ++joints_used;
  }
  const double swing_in_view = static_cast<double>(swing_counted) / static_cast<double>(evaluation_steps);
  const bool competent = static_rms <= protocol.competent_static_px && swing_rms <= protocol.competent_swing_px &&
                         swing_in_view >= protocol.competent_in_view && joints_used == options.config.joint_count();
  run.score = 0.5 * (static_rms + swing_rms);
  account(loop.counts(), run);
  run.metrics = {{"static_rms_px", static_rms},
                 {"static_in_view_fraction", static_cast<double>(static_counted) / static_cast<double>(evaluation_steps)},
                 {"static_targets", targets},
                 {"static_settled_fraction", targets > 0 ? static_cast<double>(settle_times.size()) / targets : 0.0},
                 {"static_settle_s", median_or_none(settle_times)},
                 {"static_steady_px", median_or_none(steady)},
                 {"swing_rms_px", swing_rms},
                 {"swing_in_view_fraction", swing_in_view},
                 {"swing_lag_s", lag >= 0 ? lag * period : -1.0},
                 {"cameras_apart_fraction", static_cast<double>(apart) / static_cast<double>(evaluation_steps)},
                 {"blur_losses", static_cast<double>(plant.blur_losses())},
                 {"targets_moved_into_view", static_cast<double>(plant.interventions())},
                 {"head_recentred", static_cast<double>(plant.recentred())},
                 {"joints_used", joints_used},
                 {"fixates_and_pursues", competent ? 1.0 : 0.0},
                 {"train_last_block_rms_px", run.series.empty() ? -1.0 : run.series.back()}};
  return run;
}

}  // namespace wirefit::sim
