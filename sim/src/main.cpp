// wirefit-sim: a simulated plant learning with the WFNN learner.
//
//   wirefit-sim TASK [--seed N] [--runs N] [--agent local] [--realtime] [--out DIR] [--json]
//               [--k --gamma --alpha --hidden --wires --thinks --smoothing] [task options]
//
// Runs are independent seeds (seed, seed+1, …) spread over the machine's
// cores. --json prints one summary object as the last line of stdout.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "wirefit/common/statistics.hpp"
#include "wirefit/sim/boat_protocol.hpp"
#include "wirefit/sim/controllers.hpp"

namespace {

using namespace wirefit;
using namespace wirefit::sim;

constexpr int kUsageError = 2;

/// A progress bar on stderr when it is a terminal; silent otherwise.
class ProgressBar {
 public:
  explicit ProgressBar(int total) : total_(total), enabled_(::isatty(STDERR_FILENO) != 0) {}
  void advance() {
    const int done = ++done_;
    if (!enabled_) return;
    std::lock_guard lock(mutex_);
    const int width = 40, filled = width * done / total_;
    std::fprintf(stderr, "\r[%s%s] %d/%d targets", std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(width - filled), ' ').c_str(), done, total_);
    if (done == total_) std::fprintf(stderr, "\n");
  }

 private:
  int total_;
  bool enabled_;
  std::atomic<int> done_{0};
  std::mutex mutex_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wirefit-sim: a simulated robot learning with the wire-fitted neural network"};
  std::string task_name, agent = "local", out_dir;
  std::uint64_t seed = 1;
  int runs = 1;
  bool json = false, realtime = false;
  LearnerParameters p;
  BoatProtocol boat;
  double exploration = p.exploration.probability;

  app.add_option("task", task_name, "boat (cartpole, track1d, nomad-wander, nomad-servo, hydra: see docs)")
      ->required();
  app.add_option("--seed", seed, "seed of the first run; run i uses seed + i");
  app.add_option("--runs", runs, "independent runs")->check(CLI::Range(1, 10000));
  app.add_option("--agent", agent, "local (in-process act-learn-think-MT learner)");
  app.add_flag("--realtime", realtime, "step at the task's control period");
  app.add_option("--out", out_dir, "write per-run CSV, summary.json and final snapshots here");
  app.add_flag("--json", json, "print the summary as one JSON object, last line of stdout");
  app.add_option("--k", p.advantage_k, "advantage learning factor k (Eq 4.1)")->capture_default_str();
  app.add_option("--gamma", p.gamma, "discount factor")->capture_default_str();
  app.add_option("--alpha", p.alpha, "learning rate (per layer alpha/sqrt(fan-in))")->capture_default_str();
  app.add_option("--hidden", p.hidden, "hidden neurons")->capture_default_str();
  app.add_option("--wires", p.wires, "wires")->capture_default_str();
  app.add_option("--thinks", p.thinks, "experience replays per action")->capture_default_str();
  app.add_option("--smoothing", p.smoothing, "smoothing factor c (Eq 3.1)")->capture_default_str();
  app.add_option("--exploration", exploration, "probability of a uniformly random action")
      ->capture_default_str();
  app.add_option("--targets", boat.targets, "boat: targets per run")->check(CLI::Range(1, 100000));
  app.add_option("--steps-per-target", boat.steps_per_target, "boat: steps per target")
      ->check(CLI::Range(1, 1000000));
  CLI11_PARSE(app, argc, argv);

  if (task_name != "boat") {
    std::fprintf(stderr, "wirefit-sim: task '%s' is not available in this build (available: boat)\n",
                 task_name.c_str());
    return kUsageError;
  }
  if (agent != "local") {
    std::fprintf(stderr, "wirefit-sim: agent '%s' is not available in this build (available: local)\n",
                 agent.c_str());
    return kUsageError;
  }
  p.exploration.probability = exploration;
  if (const std::string problem = p.validate(); !problem.empty()) {
    std::fprintf(stderr, "wirefit-sim: %s\n", problem.c_str());
    return kUsageError;
  }
  boat.score_to = boat.targets;
  boat.score_from = std::max(1, boat.targets - 4);
  boat.realtime = realtime;

  if (!out_dir.empty()) std::filesystem::create_directories(out_dir);
  std::vector<BoatRun> results(static_cast<std::size_t>(runs));
  std::vector<Snapshot> snapshots(static_cast<std::size_t>(runs));
  ProgressBar bar(runs * boat.targets);
  std::atomic<int> next{0};
  const auto start = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (int i = next++; i < runs; i = next++) {
      LearnerParameters run_parameters = p;
      run_parameters.seed = seed + static_cast<std::uint64_t>(i);
      LearnerController learner(BoatTask::kStateSize, 2, run_parameters);
      auto progress = [&](int, int) { bar.advance(); };
      results[static_cast<std::size_t>(i)] =
          run_boat_protocol(learner, boat, run_parameters.seed, progress);
      snapshots[static_cast<std::size_t>(i)] = learner.learner().snapshot();
    }
  };
  const unsigned workers = std::max(1u, std::min<unsigned>(std::thread::hardware_concurrency(),
                                                            static_cast<unsigned>(runs)));
  std::vector<std::thread> pool;
  for (unsigned w = 0; w < workers; ++w) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // The hand-coded and random controllers on the same protocol and seeds.
  std::vector<double> scores, baseline_scores, random_scores;
  BoatProtocol references = boat;  // the reference controllers need no pacing
  references.realtime = false;
  for (int i = 0; i < runs; ++i) {
    scores.push_back(results[static_cast<std::size_t>(i)].score);
    BoatBaseline baseline;
    baseline_scores.push_back(run_boat_protocol(baseline, references, seed + static_cast<std::uint64_t>(i)).score);
    RandomController random(seed + static_cast<std::uint64_t>(i));
    random_scores.push_back(run_boat_protocol(random, references, seed + static_cast<std::uint64_t>(i)).score);
  }

  nlohmann::json summary = {
      {"task", task_name},
      {"score_name", "mean_distance_to_target"},
      {"score_detail", "mean over targets " + std::to_string(boat.score_from) + "-" +
                           std::to_string(boat.score_to) + " of the mean distance over each target's " +
                           std::to_string(boat.steps_per_target) + " steps (thesis 4.2)"},
      {"lower_is_better", true},
      {"scores", scores},
      {"median", median(scores)},
      {"baseline", median(baseline_scores)},
      {"random", median(random_scores)},
      {"runs", runs},
      {"seed", seed},
      {"seconds", seconds},
      {"parameters", {{"k", p.advantage_k}, {"gamma", p.gamma}, {"alpha", p.alpha},
                      {"hidden", p.hidden}, {"wires", p.wires}, {"thinks", p.thinks},
                      {"smoothing", p.smoothing}, {"exploration", exploration}}},
  };

  if (!out_dir.empty()) {
    for (int i = 0; i < runs; ++i) {
      const auto& r = results[static_cast<std::size_t>(i)];
      std::ofstream csv(std::filesystem::path(out_dir) / ("run_" + std::to_string(i) + ".csv"));
      csv.precision(17);
      csv << "target,mean_distance\n";
      for (std::size_t t = 0; t < r.target_scores.size(); ++t) csv << t + 1 << "," << r.target_scores[t] << "\n";
      const auto path = (std::filesystem::path(out_dir) / ("run_" + std::to_string(i) + ".wfs")).string();
      if (save_snapshot(path, snapshots[static_cast<std::size_t>(i)]) != SnapshotError::ok) {
        std::fprintf(stderr, "wirefit-sim: could not write %s\n", path.c_str());
        return 1;
      }
    }
    std::ofstream(std::filesystem::path(out_dir) / "summary.json") << summary.dump(2) << "\n";
  }

  if (json) {
    std::cout << summary.dump() << std::endl;
  } else {
    std::printf("%s: %d run(s) in %.1f s\n", task_name.c_str(), runs, seconds);
    for (int i = 0; i < runs; ++i) std::printf("  run %d (seed %llu): %.4f\n", i,
                                               static_cast<unsigned long long>(seed + static_cast<std::uint64_t>(i)), scores[static_cast<std::size_t>(i)]);
    std::printf("median %.4f   hand-coded baseline %.4f   random %.4f   (mean distance to target, lower is better)\n",
                median(scores), median(baseline_scores), median(random_scores));
  }
  return 0;
}
