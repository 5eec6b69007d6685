// wirefit-sim: a simulated plant learning with the WFNN learner.
//
//   wirefit-sim TASK [--seed N] [--runs N] [--agent local|udp://H:P[,…]|dds://D/P] [--session ID]
//               [--realtime] [--out DIR] [--json]
//               [--k --gamma --alpha --hidden --wires --thinks --smoothing …]
//               [--sensing-delay N] [--actuation-delay N] [task options]
//
// Runs are independent seeds (seed, seed+1, …) spread over the machine's
// cores. --json prints one summary object as the last line of stdout. The
// options are invocation.hpp's; the runs runner.cpp's; the report
// summary.cpp's.

#include <cstdio>

#include "invocation.hpp"
#include "wirefit/command_line.hpp"

int main(int argc, char** argv) {
  using namespace wirefit::sim;
  CLI::App app{"wirefit-sim: a simulated robot learning with the wire-fitted neural network"};
  Invocation in(argc, argv);
  in.declare_run(app);
  in.declare_learner(app);
  in.declare_tasks(app);
  if (const auto status = wirefit::parse_command_line(app, argc, argv, kUsageError)) return *status;
  if (!in.finish()) return kUsageError;
  std::vector<RunRecord> records;
  double seconds = 0;
  if (const std::string error = run_all(in, records, seconds); !error.empty()) {
    std::fprintf(stderr, "wirefit-sim: %s\n", error.c_str());
    return 1;
  }
  return report(in, records, seconds);
}
