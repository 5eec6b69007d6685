// wirefit-sim's runs: one per seed, spread over the machine's cores, each with its learners (one
// per learning behaviour, each with its hand-coded teacher for --passive-steps) and, with --trace,
// its per-step trajectory.

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "invocation.hpp"

namespace wirefit::sim {

namespace {

/// A progress bar on stderr when it is a terminal; silent otherwise.
class ProgressBar {
 public:
  ProgressBar(int total, std::string unit)
      : total_(std::max(1, total)), unit_(std::move(unit)), enabled_(::isatty(STDERR_FILENO) != 0) {}
  void advance() {
    const int done = ++done_;
    if (!enabled_) return;
    std::lock_guard lock(mutex_);
    const int width = 40, filled = std::min(width, width * done / total_);
    std::fprintf(stderr, "\r[%s%s] %d/%d %s", std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(width - filled), ' ').c_str(), done, total_,
                 unit_.c_str());
    if (done >= total_) std::fprintf(stderr, "\n");
  }
  void finish() {
    if (enabled_ && done_ < total_) std::fprintf(stderr, "\n");
  }

 private:
  int total_;
  std::string unit_;
  bool enabled_;
  std::atomic<int> done_{0};
  std::mutex mutex_;
};

}  // namespace

std::string run_all(const Invocation& in, std::vector<RunRecord>& records, double& seconds) {
  const TaskSpec* spec = in.spec;
  const SimOptions& o = in.o;
  const LearnerParameters& p = in.p;
  const int runs = in.runs;
  const bool trace = in.trace;
  const std::uint64_t seed = in.seed;
  const std::filesystem::path out(in.out_dir);
  if (!in.out_dir.empty()) std::filesystem::create_directories(out);
  records.assign(static_cast<std::size_t>(runs), RunRecord{});
  ProgressBar bar(runs * spec->units(o), spec->unit_name());
  std::atomic<int> next{0};
  std::atomic<bool> trace_failed{false};
  const auto start = std::chrono::steady_clock::now();
  std::mutex error_mutex;
  std::string run_error;
  auto worker = [&] {
    for (int i = next++; i < runs; i = next++) try {
      LearnerParameters run_parameters = p;
      run_parameters.seed = seed + static_cast<std::uint64_t>(i);
      // One learner per learning behaviour (two when foraging, Fig 6.3), each
      // with its hand-coded teacher for --passive-steps.
      std::vector<std::unique_ptr<LearnerController>> learners;
      std::vector<std::unique_ptr<Controller>> teachers;
      std::vector<std::unique_ptr<PassiveThenActive>> drivers;
      std::vector<Controller*> controllers;
      for (int l = 0; l < spec->learners(); ++l) {
        LearnerParameters lp = run_parameters;
        lp.seed = run_parameters.seed + 1000003ULL * static_cast<std::uint64_t>(l);
        Agent run_agent = in.where;
        run_agent.session = in.session + static_cast<std::uint32_t>(i) + 65536U * static_cast<std::uint32_t>(l);
        if (run_agent.master_key) run_agent.key = proto::session_key(*run_agent.master_key, run_agent.session);
        const LearnerSetup setup = spec->learner_setup(o, l);
        learners.push_back(std::make_unique<LearnerController>(
            spec->state_size(o, l) + o.delays.extra_state(spec->action_size(o)), spec->action_size(o), lp,
            spec->transforms(o, l), run_agent, setup.filter, setup.limits));
        if (in.veto_executed_only) learners.back()->learn_executed_only();
        teachers.push_back(spec->baseline(o, l));
        drivers.push_back(std::make_unique<PassiveThenActive>(*teachers.back(), *learners.back(), o.passive_steps,
                                                              in.exploration, lp.seed ^ 0x5eedULL));
        controllers.push_back(drivers.back().get());
      }
      std::ofstream trace_file;
      Trace tracer;
      if (trace) {
        trace_file.open(out / ("run_" + std::to_string(i) + "_trace.csv"));
        trace_file.precision(9);
        trace_file << spec->trace_columns() << "\n";
        tracer = [&trace_file](std::span<const double> row) {
          for (std::size_t c = 0; c < row.size(); ++c) trace_file << (c ? "," : "") << row[c];
          trace_file << "\n";
        };
      }
      auto& record = records[static_cast<std::size_t>(i)];
      record.result = spec->run(controllers, o, run_parameters.seed, [&](int, int) { bar.advance(); }, tracer);
      for (const auto& learner : learners) {
        record.snapshots.push_back(learner->client().snapshot());
        record.counters.push_back(learner->client().stats());
      }
      if (trace && !trace_file) trace_failed = true;
    } catch (const std::exception& e) {
      std::lock_guard lock(error_mutex);
      run_error = e.what();
      next = runs;  // stop handing out runs
    }
  };
  const unsigned workers = std::max(1u, std::min<unsigned>(std::thread::hardware_concurrency(),
                                                            static_cast<unsigned>(runs)));
  std::vector<std::thread> pool;
  for (unsigned w = 0; w < workers; ++w) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  bar.finish();
  seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!run_error.empty()) return run_error;
  if (trace_failed) return "could not write a trace file in " + in.out_dir;
  return {};
}

}  // namespace wirefit::sim
