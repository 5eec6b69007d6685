#pragma once
// One wirefit-sim command line: what it asks for, declared in three groups (options_run.cpp: the
// task, the runs, where the learner thinks and what is written; options_learner.cpp: the learner;
// options_tasks.cpp: each task's options), then checked and turned into the simulator's options.
// runner.cpp runs it and summary.cpp reports it; main.cpp parses and calls.

#include <CLI/CLI.hpp>
#include <cstdint>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "wirefit/client.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/sim/controllers.hpp"
#include "wirefit/sim/suite.hpp"

namespace wirefit::sim {

inline constexpr int kUsageError = 2;

struct Invocation {
  /// `--defaults` is read from argv before the options are declared: it chooses the values they
  /// start from (and show in --help).
  Invocation(int argc, char** argv);

  void declare_run(CLI::App& app);      // options_run.cpp
  void declare_learner(CLI::App& app);  // options_learner.cpp
  void declare_tasks(CLI::App& app);    // options_tasks.cpp
  /// After parsing: the options as the simulator takes them. False (the problem printed) on a
  /// usage error.
  bool finish();

  // The run (options_run.cpp).
  std::string task_name, agent = "local", out_dir;
  std::uint64_t seed = 1;
  int runs = 1;
  bool json = false, trace = false;
  std::string defaults;
  LearnerParameters p;
  SimOptions o;
  double exploration = 0.0;
  std::string names;  // of the tasks this build has
  std::uint32_t session = 0;
  double server_wait = 30.0;
  std::string key_file, master_key_file;
  bool insecure = false;
  std::string follow = "first";
  std::string server_key_file;
  bool unpinned = false;
  std::string think_priority = "idle";

  // The learner (options_learner.cpp).
  std::map<std::string, Algorithm> algorithms{{"thesis", Algorithm::thesis}, {"modern", Algorithm::modern}};
  std::string algorithm;
  bool no_twin = false;
  bool absolute_smoothing = false;
  std::map<std::string, ExplorationKind> exploration_kinds{{"uniform", ExplorationKind::uniform},
                                                           {"gaussian", ExplorationKind::gaussian},
                                                           {"sinusoidal", ExplorationKind::sinusoidal},
                                                           {"correlated", ExplorationKind::correlated},
                                                           {"none", ExplorationKind::none}};
  std::string exploration_kind;
  bool no_divergence = false;
  std::map<std::string, DivergenceMode> divergence_modes{{"absolute", DivergenceMode::absolute},
                                                         {"relative", DivergenceMode::relative}};
  std::string divergence_mode;
  std::map<std::string, ScalingMode> scaling_modes;
  std::string scaling;
  bool raw_reward = false;
  std::map<std::string, DerivativeMode> derivative_modes;
  std::string derivatives;
  bool veto_executed_only = false;
  bool no_pending = false;

  // The tasks (options_tasks.cpp).
  std::map<std::string, BoatIntegration> integrations;
  std::string integration = boat_integration_name(o.boat.integration);
  long train_steps = 0;
  int evaluation_episodes = 0;
  double control_hz = 0.0;
  static constexpr double kRadiansPerDegree = std::numbers::pi / 180.0;
  double camera_tilt = o.nomad.plant.camera.tilt / kRadiansPerDegree, camera_yaw = 0.0;
  bool misaligned = false;
  std::map<std::string, NomadOptions::VetoAction> veto_actions{{"stop", NomadOptions::VetoAction::stop},
                                                               {"turn-away", NomadOptions::VetoAction::turn_away}};
  std::string veto_action = "turn-away";
  bool no_sharing = false;
  std::string hydra_config = o.hydra.plant.config.name(), hydra_target = hydra_target_name(o.hydra.train);
  double hydra_speed = o.hydra.plant.max_velocity[3];

  // Set by finish().
  const TaskSpec* spec = nullptr;
  Agent where;
  bool defaults_explore = false;  // the client's modern defaults chose the exploration, not the task

 private:
  bool finish_tasks();    // options_tasks.cpp
  bool finish_run();      // options_run.cpp
  bool finish_learner();  // options_learner.cpp
};

/// Prints "wirefit-sim: PROBLEM" on stderr; false, for `return usage(...)` in finish.
bool usage(const std::string& problem);

/// What one learning run leaves behind.
struct RunRecord {
  RunResult result;
  std::vector<Snapshot> snapshots;    // one per learner
  std::vector<ClientStats> counters;  // one per learner
};

/// Every run of `in` (runner.cpp), spread over the cores. Empty when they all ran; otherwise why
/// not (the exit status is 1).
std::string run_all(const Invocation& in, std::vector<RunRecord>& records, double& seconds);

/// The runs scored beside the hand-coded and random controllers on the same protocol and seeds,
/// printed and (with --out) written (summary.cpp). The exit status.
int report(const Invocation& in, const std::vector<RunRecord>& records, double seconds);

}  // namespace wirefit::sim
