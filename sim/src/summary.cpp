// wirefit-sim's report: every run scored beside the hand-coded and random controllers on the
// same protocol and seeds, the summary object (--json's last line, --out's summary.json) with the
// parameters and each task's own options, the per-run series and snapshots (--out), or text.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "invocation.hpp"
#include "wirefit/common/parameter_json.hpp"
#include "wirefit/common/statistics.hpp"
#include "wirefit/common/think_engine.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit::sim {

namespace {

/// The name under which `kinds` lists `kind`.
std::string kind_name(const std::map<std::string, ExplorationKind>& kinds, ExplorationKind kind) {
  for (const auto& [name, k] : kinds) {
    if (k == kind) return name;
  }
  return "unknown";
}

nlohmann::json metrics_json(const RunResult& r) {
  nlohmann::json m = nlohmann::json::object();
  for (const auto& [name, value] : r.metrics) m[name] = value;
  return m;
}

// A real that may not be known yet (NaN): null in JSON, as in the server's /status.
nlohmann::json json_number(double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); }
nlohmann::json json_number(std::uint64_t v) { return v; }

nlohmann::json counters_json(const ClientStats& c) {
  nlohmann::json rejected = nlohmann::json::object();
  for (std::size_t i = 0; i < c.rejected.size(); ++i) {
    if (c.rejected[i] != 0) rejected[std::string(to_string(static_cast<Status>(i)))] = c.rejected[i];
  }
  nlohmann::json j = {{"acts", c.acts}, {"learned", c.learned}, {"rejected", rejected}, {"vetoes", c.vetoes},
          {"remote", c.remote}, {"pinned", c.pinned}, {"snapshots_bad_signature", c.snapshots_bad_signature},
          {"hellos_bad_signature", c.hellos_bad_signature},
          {"experiences_sent", c.experiences_sent}, {"experiences_resent", c.experiences_resent},
          {"durable_acknowledged", c.durable_acknowledged},
          {"unacknowledged_overwritten", c.unacknowledged_overwritten}, {"snapshots_applied", c.snapshots_applied},
          {"snapshots_refused", c.snapshots_refused}, {"weight_wait_timeouts", c.weight_wait_timeouts},
          {"servers_known", c.servers_known}, {"servers_heard", c.servers_heard}, {"best_switches", c.best_switches},
          {"server_switches", c.server_switches}, {"followed_server_id", c.followed_server_id}};
  for_each_learner_counter([&](const CounterInfo& info, const auto& v) { j[info.name] = json_number(v); }, c);
  return j;
}

}  // namespace

int report(const Invocation& in, const std::vector<RunRecord>& records, double seconds) {
  const TaskSpec* spec = in.spec;
  const SimOptions& o = in.o;
  const LearnerParameters& p = in.p;
  const int runs = in.runs;
  const std::uint64_t seed = in.seed;
  const std::string& out_dir = in.out_dir;
  const std::filesystem::path out(out_dir);
  // The hand-coded and random controllers on the same protocol and seeds.
  SimOptions references = o;  // the reference controllers need no pacing
  references.realtime = false;
  references.passive_steps = 0;
  std::vector<double> scores, baseline_scores, random_scores;
  nlohmann::json details = nlohmann::json::array();
  bool saturation_warned = false;
  for (int i = 0; i < runs; ++i) {
    const auto& record = records[static_cast<std::size_t>(i)];
    const std::uint64_t run_seed = seed + static_cast<std::uint64_t>(i);
    scores.push_back(record.result.score);
    std::vector<std::unique_ptr<Controller>> baselines, randoms;
    std::vector<Controller*> baseline_controllers, random_controllers;
    for (int l = 0; l < spec->learners(); ++l) {
      baselines.push_back(spec->baseline(o, l));
      baseline_controllers.push_back(baselines.back().get());
      randoms.push_back(std::make_unique<RandomController>(run_seed + 7919ULL * static_cast<std::uint64_t>(l)));
      random_controllers.push_back(randoms.back().get());
    }
    const RunResult baseline_run = spec->run(baseline_controllers, references, run_seed);
    baseline_scores.push_back(baseline_run.score);
    const RunResult random_run = spec->run(random_controllers, references, run_seed);
    random_scores.push_back(random_run.score);
    nlohmann::json learners = nlohmann::json::object();
    for (int l = 0; l < spec->learners(); ++l) {
      const ClientStats& c = record.counters[static_cast<std::size_t>(l)];
      learners[spec->learner_name(l)] = counters_json(c);
      if (!saturation_warned && rewards_mostly_saturated(c.rewards_saturated, c.stored)) {
        saturation_warned = true;
        std::fprintf(stderr,
                     "wirefit-sim: warning: %llu of %llu rewards beyond +-%g saturate the reward transform (Eq 3.6); "
                     "scale them down (docs/EMBEDDING.md, \"Rewards and units\")\n",
                     static_cast<unsigned long long>(c.rewards_saturated), static_cast<unsigned long long>(c.stored),
                     reward_saturation_limit);
      }
    }
    details.push_back({{"seed", run_seed}, {"score", record.result.score},
                       {"baseline", {{"score", baseline_run.score}, {"metrics", metrics_json(baseline_run)}}},
                       {"random", {{"score", random_run.score}, {"metrics", metrics_json(random_run)}}},
                       {"metrics", metrics_json(record.result)},
                       {"steps", record.result.steps}, {"irrelevant", record.result.irrelevant},
                       {"terminal", record.result.terminal}, {"invalid", record.result.invalid},
                       {"vetoed", record.result.vetoed},
                       {"series", record.result.series},
                       {"learner", counters_json(record.counters.front())},
                       {"scaling", scaling_in_use_json(record.snapshots.front())},
                       {"learners", learners}});
  }

  nlohmann::json summary = {
      {"task", in.task_name},
      {"score_name", spec->score_name()},
      {"score_detail", spec->score_detail(o)},
      {"series_name", spec->series_name()},
      {"lower_is_better", spec->lower_is_better()},
      {"scores", scores},
      {"median", median(scores)},
      {"baseline", median(baseline_scores)},
      {"random", median(random_scores)},
      {"baseline_scores", baseline_scores},
      {"random_scores", random_scores},
      {"runs", runs},
      {"seed", seed},
      {"seconds", seconds},
      {"run_details", details},
      {"parameters", {{"defaults", in.defaults}, {"exploration", in.exploration}, {"follow", in.follow},
                      {"phantom", o.phantom}, {"mirror", o.mirror},
                      {"passive_steps", o.passive_steps},
                      {"boat_baseline_gain", o.boat_baseline_gain},
                      {"boat_integration", boat_integration_name(o.boat.integration)},
                      {"boat_baseline_thrust_limit", o.boat_baseline_limit},
                      {"sensing_delay", o.delays.sensing}, {"actuation_delay", o.delays.actuation},
                      {"pending_commands_in_state", o.delays.pending_commands_in_state},
                      {"veto_learns_executed_only", in.veto_executed_only},
                      {"exploration_kind", !in.exploration_kind.empty() ? in.exploration_kind
                                           : in.defaults_explore  ? kind_name(in.exploration_kinds, p.exploration.kind)
                                                               : std::string("task default")},
                      {"exploration_sigma", p.exploration.sigma}}},
  };
  add_parameter_record(summary["parameters"], p);

  if (spec->name() == "hydra") {
    const HydraOptions& h = o.hydra.plant;
    summary["hydra"] = {{"config", h.config.name()}, {"state_size", h.config.state_size()},
                        {"action_size", h.config.action_size()}, {"train", hydra_target_name(o.hydra.train)},
                        {"train_actions", o.hydra.train_actions}, {"evaluate_seconds", o.hydra.evaluate_seconds},
                        {"camera_delay_actions", o.hydra_camera_delay}, {"actuation_frames", h.actuation_frames},
                        {"parallax", h.parallax}, {"tilt_mismatch", h.tilt_mismatch}, {"pixel_noise", h.pixel_noise},
                        {"blur_speed", h.blur_speed}, {"smooth_weight", h.smooth_weight},
                        {"velocity_weight", h.velocity_weight}, {"settle_pixels", o.hydra.settle_pixels},
                        {"joint_speed", h.max_velocity[3]}};
  }
  if (spec->name().rfind("nomad", 0) == 0) {
    const NomadOptions& n = o.nomad.plant;
    summary["nomad"] = {{"map", n.map.empty() ? std::string("task default") : n.map},
                        {"camera_height", n.camera.height}, {"camera_tilt_rad", n.camera.tilt},
                        {"camera_yaw_rad", n.camera.yaw}, {"camera_left", n.camera.left},
                        {"carpet_noise", n.carpet_noise}, {"lighting", n.lighting},
                        {"alpha", n.alpha}, {"beta", n.beta}, {"track_noise", n.track_noise},
                        {"track_loss", n.track_loss}, {"encoder_noise", n.encoder_noise},
                        {"encoder_glitch", n.encoder_glitch}, {"sensing_frames", n.sensing_frames},
                        {"actuation_frames", n.actuation_frames},
                        {"veto_action", in.veto_action},
                        {"smooth_against", n.smooth_against_next ? "next state" : "state"},
                        {"servo_energy", n.servo_energy}, {"servo_smooth", n.servo_smooth},
                        {"wander_carpet", n.wander_carpet}, {"wander_forward", n.wander_forward},
                        {"wander_smooth", n.wander_smooth}, {"max_change", o.nomad_max_change},
                        {"actions", o.nomad.actions}, {"experiences", o.nomad.experiences},
                        {"evaluations", o.nomad.evaluations}, {"tolerance", o.nomad.tolerance},
                        {"hold_steps", o.nomad.hold_steps}, {"pursue_every", o.nomad.pursue_every},
                        {"behaviour_sharing", o.nomad.share}};
  }

  if (!out_dir.empty()) {
    for (int i = 0; i < runs; ++i) {
      const auto& r = records[static_cast<std::size_t>(i)];
      std::ofstream csv(out / ("run_" + std::to_string(i) + ".csv"));
      csv.precision(17);
      csv << "unit," << spec->series_name() << "\n";
      for (std::size_t t = 0; t < r.result.series.size(); ++t) csv << t + 1 << "," << r.result.series[t] << "\n";
      bool saved = static_cast<bool>(csv);
      for (int l = 0; l < spec->learners(); ++l) {
        // run_I.wfs for the first learner, run_I_BEHAVIOUR.wfs for the others.
        const std::string suffix = l == 0 ? "" : "_" + spec->learner_name(l);
        const auto path = (out / ("run_" + std::to_string(i) + suffix + ".wfs")).string();
        saved = saved && save_snapshot(path, r.snapshots[static_cast<std::size_t>(l)]) == SnapshotError::ok;
      }
      if (!saved) {
        std::fprintf(stderr, "wirefit-sim: could not write run %d's results in %s\n", i, out_dir.c_str());
        return 1;
      }
    }
    std::ofstream(out / "summary.json") << summary.dump(2) << "\n";
  }

  if (in.json) {
    std::cout << summary.dump() << std::endl;
  } else {
    std::printf("%s: %d run(s) in %.1f s\n", in.task_name.c_str(), runs, seconds);
    for (int i = 0; i < runs; ++i) {
      std::printf("  run %d (seed %llu): %.4f\n", i,
                  static_cast<unsigned long long>(seed + static_cast<std::uint64_t>(i)),
                  scores[static_cast<std::size_t>(i)]);
    }
    std::printf("median %.4f   hand-coded baseline %.4f   random %.4f   (%s, %s is better)\n",
                median(scores), median(baseline_scores), median(random_scores),
                spec->score_name().c_str(), spec->lower_is_better() ? "lower" : "higher");
  }
  return 0;
}

}  // namespace wirefit::sim
