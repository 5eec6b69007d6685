// wirefit-sim's run options: the task, the seeds, where the learner thinks (in process or on
// servers, with their keys), pacing and what is written.

#include <cstdio>
#include <string_view>

#include "invocation.hpp"
#include "wirefit/key_option.hpp"

namespace wirefit::sim {

namespace {

/// `--defaults`, read before the other options are declared. The last one given wins; CLI11
/// checks the value when it parses.
std::string defaults_named(int argc, char** argv) {
  std::string name = "thesis";
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "--defaults" && i + 1 < argc) name = argv[i + 1];
    else if (arg.starts_with("--defaults=")) name = std::string(arg.substr(11));
  }
  return name;
}

LearnerParameters defaults_for(const std::string& name) {
  return name == "client" ? client_parameters() : name == "client-thesis" ? thesis_client_parameters() : LearnerParameters{};
}

}  // namespace

bool usage(const std::string& problem) {
  std::fprintf(stderr, "wirefit-sim: %s\n", problem.c_str());
  return false;
}

Invocation::Invocation(int argc, char** argv) : defaults(defaults_named(argc, argv)), p(defaults_for(defaults)) {
  exploration = p.exploration.probability;
  algorithm = mode_name(p.algorithm);
  scaling = mode_name(p.scaling.mode);
  derivatives = derivative_mode_name(p.derivatives);
}

void Invocation::declare_run(CLI::App& app) {
  for (auto n : task_names()) names += (names.empty() ? "" : ", ") + std::string(n);
  app.add_option("task", task_name, "task: " + names)->required();
  app.add_option("--seed", seed, "seed of the first run; run i uses seed + i");
  app.add_option("--runs", runs, "independent runs")->check(CLI::Range(1, 10000));
  app.add_option("--agent", agent,
                 "local (in-process act-learn-think-MT learner), udp://HOST:PORT[,udp://HOST:PORT...] or "
                 "dds://DOMAIN/PARTITION, where the servers are found "
                 "(think servers; run them with --budgeted for the thesis's fixed thinks per action)");
  app.add_option("--session", session, "with servers: the session of the first run; run i uses session + i "
                                        "(default: the seed)");
  app.add_option("--server-wait", server_wait, "with servers: seconds to wait for the first server's answer")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  auto* robot_key =
      app.add_option("--key", key_file,
                     "with servers: the robot's key, for its one session (wirefit-keygen --robot; PROTOCOL.md §8)");
  app.add_option("--master-key", master_key_file,
                 "with servers, instead of --key: the deployment's master key (the servers' --key); each run's key "
                 "is derived for its session, as a fleet's robots each hold their own")
      ->excludes(robot_key);
  app.add_flag("--insecure", insecure, "with servers: no key (a server run with --insecure, trusted network only)");
  app.add_option("--follow", follow,
                 "with several servers: follow the first that answers (until it goes silent) or the best, the one "
                 "whose weights' error over the newest experiences is lowest (PROTOCOL.md §4)")
      ->check(CLI::IsMember({"first", "best"}))
      ->capture_default_str();
  app.add_option("--server-key", server_key_file,
                 "with servers and --key: the servers' public key (wirefit-keygen --signing's FILE.pub); only weights "
                 "they signed are applied (PROTOCOL.md §8)");
  app.add_flag("--unpinned", unpinned,
               "with servers and --key, no --server-key: take weights from any holder of the session key (a trusted "
               "lab only: any robot of the session could drive this one)");
  app.add_flag("--realtime", o.realtime,
               "step at the task's control period and never wait for thinking, which runs beside the loop "
               "within its budget of `thinks` replays per experience (a robot's real time)");
  app.add_option("--think-priority", think_priority,
                 "with --agent local: the think thread's priority, idle (the spare cycles, the default) or normal")
      ->check(CLI::IsMember({"idle", "normal"}))->capture_default_str();
  app.add_option("--out", out_dir, "write per-run CSV, summary.json and final snapshots here");
  app.add_flag("--trace", trace, "with --out: also write each run's per-step trajectory");
  app.add_flag("--json", json, "print the summary as one JSON object, last line of stdout");
  app.add_option("--defaults", defaults,
                 "the parameters the options below start from: thesis (§4.4, raw signals), client (what "
                 "wirefit::ClientOptions starts from for a plant of one's own: the modern learner with Q3C's "
                 "action-conditioned values, a following online scaling, gamma 0.99, correlated exploration, a "
                 "relative divergence watch; docs/EMBEDDING.md, The client's defaults) or client-thesis (the thesis's "
                 "learner as a client started it before: online scaling, gamma 0.9, k 0.3, 20 hidden units, wire "
                 "bound 0.95); --help shows the chosen ones")
      ->check(CLI::IsMember({"thesis", "client", "client-thesis"}))->capture_default_str();
}

bool Invocation::finish_run() {
  spec = find_task(task_name);
  if (spec == nullptr) {
    return usage("task '" + task_name + "' is not available in this build (available: " + names + ")");
  }
  if (const std::string problem = parse_agent(agent, where); !problem.empty()) return usage(problem);
  if (!where.servers.empty() && (o.phantom > 0.0 || o.mirror > 0.0)) {
    return usage("--phantom and --mirror rewrite replays, which happen on the server; they need --agent local");
  }
  if (!where.servers.empty()) {
    const bool keyed = !key_file.empty() || !master_key_file.empty();
    if (keyed == insecure) {
      return usage("with servers give the robot's key (--key FILE), the master key (--master-key FILE) or --insecure");
    }
    if (!key_file.empty() && !read_key_option("wirefit-sim", "--key", key_file, where.key)) return false;
    if (!master_key_file.empty() &&
        !read_key_option("wirefit-sim", "--master-key", master_key_file, where.master_key)) {
      return false;
    }
    if (!key_file.empty() && (runs > 1 || spec->learners() > 1)) {
      return usage("--key is one robot's key, for one session; these runs use " +
                   std::to_string(runs * spec->learners()) + " sessions: give --master-key, or one run");
    }
    if (keyed && server_key_file.empty() == !unpinned) {
      return usage(unpinned ? "--server-key and --unpinned exclude each other"
                            : "with a key, pin the servers' public key (--server-key FILE.pub, wirefit-keygen "
                              "--signing) or say --unpinned");
    }
    if (insecure && unpinned) return usage("--unpinned needs --key");
    if (!server_key_file.empty() &&
        !read_key_option("wirefit-sim", "--server-key", server_key_file, where.server_public_key, false)) {
      return false;
    }
    if (unpinned) {
      std::fprintf(stderr, "wirefit-sim: warning: --unpinned: any holder of the session key can drive this run\n");
    }
    where.unpinned = unpinned;
  }
  if (session == 0) session = static_cast<std::uint32_t>(seed);
  where.server_wait_seconds = server_wait;
  where.follow_best = follow == "best";
  where.lockstep = !o.realtime;
  parse_think_priority(think_priority, where.think_priority);
  return true;
}

bool Invocation::finish() {
  if (!finish_tasks() || !finish_run() || !finish_learner()) return false;
  std::string problem = p.validate();
  if (problem.empty()) problem = spec->check(o);
  if (problem.empty() && trace && out_dir.empty()) problem = "--trace needs --out";
  return problem.empty() || usage(problem);
}

}  // namespace wirefit::sim
