// wirefit-inspect: load a weight snapshot and look at the learned policy and
// value function (thesis Figs 3.14, 7.19, 7.22).
//
//   wirefit-inspect info   SNAPSHOT                         shape, parameters, counters
//   wirefit-inspect wires  SNAPSHOT --state a,b,…           each wire's action and q
//   wirefit-inspect q      SNAPSHOT --state … --action …    interpolated Q (Eq 3.1)
//   wirefit-inspect policy SNAPSHOT --state …               greedy action and its value
//   wirefit-inspect sweep  SNAPSHOT --state … --component i [--from --to --steps]
//   wirefit-inspect accel  SNAPSHOT --vary joint|target [head constants]   joint acceleration
//                          of a 1-joint, 1-axis HyDrA controller (Figs 7.19, 7.22), with the
//                          pendulum-model (Eq 7.1) and static-model predictions
//                                                            policy along one state component (CSV)
//   wirefit-inspect surface SNAPSHOT --state … [--steps N]  Q over a grid of the first two action
//                                                            components, the rest 0 (CSV; Fig 3.14)
// Every command takes --json. Exit status: 0 ok, 1 bad arguments, 2 unreadable
// or invalid snapshot, 3 a state or action the network cannot take.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <numbers>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "wirefit/common/parameter_json.hpp"
#include "wirefit/command_line.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace {

using wirefit::Status;

constexpr int kBadArguments = 1;
constexpr int kBadSnapshot = 2;
constexpr int kBadInput = 3;
/// Fig 7.19's slopes are fitted within this many rad of centre (15 degrees).
constexpr double kSlopeRange = 15.0 * std::numbers::pi / 180.0;

std::vector<double> parse_vector(const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    const double x = std::stod(item, &used);
    if (used != item.size()) throw std::invalid_argument("not a number: '" + item + "'");
    v.push_back(x);
  }
  return v;
}

std::string join(const std::vector<double>& v) {
  std::ostringstream os;
  os.precision(17);
  for (std::size_t i = 0; i < v.size(); ++i) os << (i ? "," : "") << v[i];
  return os.str();
}

int fail_status(const char* what, Status s) {
  std::fprintf(stderr, "wirefit-inspect: %s refused: %s\n", what, std::string(to_string(s)).c_str());
  return kBadInput;
}

/// Everything the subcommands' options say.
struct Args {
  std::string path, state_text, action_text;
  bool json = false;
  int component = 0, steps = 21;
  double from = -1.0, to = 1.0;
  std::string vary = "joint";
  double joint_limit = 0.5, joint_speed = 0.0, period = 2.0 / 30.0, half_width = 160.0;
};

/// What a subcommand works on.
struct Call {
  const Args& opt;
  wirefit::Learner& learner;
  const wirefit::Snapshot& snapshot;
  std::vector<double> state;  // --state, when the subcommand takes one
  const std::vector<double>& action;
};

// Shape, parameters and counters.
int info(Call& call) {
  auto& [opt, learner, snapshot, state, action] = call;
  nlohmann::json j = {{"inputs", snapshot.state_size}, {"actions", snapshot.action_size},
                      {"seed", snapshot.parameters.seed}, {"snapshot_id", snapshot.snapshot_id},
                      {"experiences", snapshot.experiences}, {"replays", snapshot.replays},
                      {"divergence_resets", snapshot.divergence_resets},
                      {"weights", snapshot.weights.size()}};
  wirefit::add_parameter_record(j, snapshot.parameters);
  j["scaling_in_use"] = wirefit::scaling_in_use_json(snapshot);
  if (opt.json) {
    std::cout << j.dump() << "\n";
  } else {
    for (auto& [k, v] : j.items()) std::cout << k << ": " << v << "\n";
  }
  return 0;
}

// The joint acceleration a 1-joint, 1-axis HyDrA controller commands over synthesised states
// (Figs 7.19, 7.22), beside the pendulum (Eq 7.1) and static models.
int accel(Call& call) {
  auto& [opt, learner, snapshot, state, action] = call;
  // The state of a 1-joint, 1-axis head (Fig 7.6): joint angle, joint velocity, image error, image velocity.
  if (snapshot.state_size != 4 || snapshot.action_size != 1) {
    std::fprintf(stderr,
                 "wirefit-inspect: accel analyses a 1-joint, 1-axis hydra controller (4 inputs, 1 action); "
                 "this snapshot has %u inputs and %u actions\n",
                 static_cast<unsigned>(snapshot.state_size), static_cast<unsigned>(snapshot.action_size));
    return kBadArguments;
  }
  constexpr double g = 9.81, l = 1.6, d = 0.64;  // Eq 7.1's constants (7.5.5)
  const bool joint = opt.vary == "joint";
  if (!opt.json) std::cout << (joint ? "joint_rad" : "target_px") << ",acceleration,pendulum_model,static_model\n";
  nlohmann::json rows = nlohmann::json::array();
  std::vector<double> x(4, 0.0), a(1);
  for (int i = 0; i < opt.steps; ++i) {
    const double f = -1.0 + 2.0 * i / (opt.steps - 1);
    // Fig 7.19: joint velocity, target position and velocity zero; Fig 7.22: joint position too.
    const double value = joint ? f * opt.joint_limit : f * 0.8 * opt.half_width;
    x = {joint ? f : 0.0, 0.0, joint ? 0.0 : value / opt.half_width, 0.0};
    wirefit::ActResult r;
    if (Status s = learner.greedy(x, a, &r); s != Status::ok) return fail_status("state", s);
    const double acceleration = a[0] * opt.joint_speed / opt.period;  // from rest to the commanded velocity in one action
    // The joint acceleration that keeps a swinging target centred, at rest at the top of its swing (Eq 7.1).
    double pendulum = 0.0;
    if (joint) {
      const double phi = std::asin(std::clamp(d * std::tan(value) / l, -1.0, 1.0));
      pendulum = -(g / d) * std::cos(phi) * std::sin(phi) / (1.0 + std::tan(value) * std::tan(value));
    }
    if (opt.json) {
      rows.push_back({{"x", value}, {"acceleration", acceleration}, {"pendulum_model", pendulum}, {"static_model", 0.0}});
    } else {
      std::cout << join({value, acceleration, pendulum, 0.0}) << "\n";
    }
  }
  if (opt.json) {
    nlohmann::json out{{"vary", opt.vary}, {"joint_speed", opt.joint_speed}, {"points", rows}};
    if (joint) {
      // Fig 7.19's comparison as one number each: the least-squares slope
      // of acceleration against joint angle within 15 degrees of centre.
      const auto slope = [&rows](const char* field) {
        double n = 0.0, sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0;
        for (const auto& row : rows) {
          const double u = row["x"].get<double>(), v = row[field].get<double>();
          if (std::abs(u) > kSlopeRange) continue;
          n += 1.0;
          sx += u;
          sy += v;
          sxx += u * u;
          sxy += u * v;
        }
        const double spread = n * sxx - sx * sx;
        return spread > 0.0 ? (n * sxy - sx * sy) / spread : 0.0;
      };
      out["slope"] = slope("acceleration");
      out["pendulum_slope"] = slope("pendulum_model");
    }
    std::cout << out.dump() << "\n";
  }
  return 0;
}

// Each wire's action and value for a state.
int wires(Call& call) {
  auto& [opt, learner, snapshot, state, action] = call;
  const int actions = learner.action_size();
  std::vector<double> w(static_cast<std::size_t>(learner.fitter().outputs()));
  if (Status s = learner.wires(state, w); s != Status::ok) return fail_status("state", s);
  nlohmann::json list = nlohmann::json::array();
  for (int i = 0; i < learner.fitter().wires; ++i) {
    const auto* wire = w.data() + i * (actions + 1);
    list.push_back({{"action", std::vector<double>(wire, wire + actions)}, {"q", wire[actions]}});
  }
  if (opt.json) {
    std::cout << nlohmann::json{{"wires", list}}.dump() << "\n";
  } else {
    for (const auto& wire : list) {
      std::cout << join(wire["action"].get<std::vector<double>>()) << " q=" << wire["q"] << "\n";
    }
  }
  return 0;
}

// Interpolated Q(x, u), Eq 3.1.
int q(Call& call) {
  auto& [opt, learner, snapshot, state, action] = call;
  double value = 0.0;
  if (Status s = learner.q_value(state, action, &value); s != Status::ok) {
    return fail_status("state or action", s);
  }
  if (opt.json) {
    std::cout << nlohmann::json{{"q", value}}.dump() << "\n";
  } else {
    std::cout << nlohmann::json(value).dump() << "\n";
  }
  return 0;
}

// The greedy action and its value.
int policy(Call& call) {
  auto& [opt, learner, snapshot, state, action] = call;
  const int actions = learner.action_size();
  std::vector<double> a(static_cast<std::size_t>(actions));
  wirefit::ActResult r;
  if (Status s = learner.greedy(state, a, &r); s != Status::ok) return fail_status("state", s);
  if (opt.json) {
    std::cout << nlohmann::json{{"action", a}, {"value", r.value}, {"wire", r.wire}}.dump() << "\n";
  } else {
    std::cout << "action " << join(a) << " value " << nlohmann::json(r.value).dump() << "\n";
  }
  return 0;
}

// Fig 3.14: the action-values of one state, over the action space.
int surface(Call& call) {
  auto& [opt, learner, snapshot, state, action] = call;
  const int actions = learner.action_size();
  // Fig 3.14: the action-values of one state, over the action space.
  std::vector<double> u(static_cast<std::size_t>(actions), 0.0);
  const int second = actions > 1 ? opt.steps : 1;
  nlohmann::json rows = nlohmann::json::array();
  if (!opt.json) std::cout << (actions > 1 ? "u0,u1,q\n" : "u0,q\n");
  for (int i = 0; i < opt.steps; ++i) {
    for (int j = 0; j < second; ++j) {
      u[0] = -1.0 + 2.0 * i / (opt.steps - 1);
      if (actions > 1) u[1] = -1.0 + 2.0 * j / (opt.steps - 1);
      double value = 0.0;
      if (Status s = learner.q_value(state, u, &value); s != Status::ok) {
        return fail_status("state", s);
      }
      if (opt.json) {
        rows.push_back({{"action", u}, {"q", value}});
      } else {
        std::cout << join(std::vector<double>(u.begin(), u.begin() + std::min(actions, 2))) << ","
                  << nlohmann::json(value).dump() << "\n";
      }
    }
  }
  if (opt.json) std::cout << nlohmann::json{{"points", rows}}.dump() << "\n";
  return 0;
}

// The policy along one state component.
int sweep(Call& call) {
  auto& [opt, learner, snapshot, state, action] = call;
  const int actions = learner.action_size();
  if (opt.component < 0 || opt.component >= static_cast<int>(state.size())) {
    std::fprintf(stderr, "wirefit-inspect: --component %d is outside the state (size %zu)\n",
                 opt.component, state.size());
    return kBadArguments;
  }
  nlohmann::json rows = nlohmann::json::array();
  if (!opt.json) {
    std::cout << "x" << opt.component;
    for (int j = 0; j < actions; ++j) std::cout << ",u" << j;
    std::cout << ",value\n";
  }
  std::vector<double> a(static_cast<std::size_t>(actions));
  for (int i = 0; i < opt.steps; ++i) {
    state[static_cast<std::size_t>(opt.component)] = opt.from + (opt.to - opt.from) * i / (opt.steps - 1);
    wirefit::ActResult r;
    if (Status s = learner.greedy(state, a, &r); s != Status::ok) return fail_status("state", s);
    if (opt.json) {
      rows.push_back({{"x", state[static_cast<std::size_t>(opt.component)]}, {"action", a}, {"value", r.value}});
    } else {
      std::cout << join({state[static_cast<std::size_t>(opt.component)]}) << "," << join(a) << ","
                << nlohmann::json(r.value).dump() << "\n";
    }
  }
  if (opt.json) std::cout << nlohmann::json{{"component", opt.component}, {"points", rows}}.dump() << "\n";
  return 0;
}

/// One subcommand: its name, what it does, whether it takes --state, its own options and what it runs.
struct Command {
  const char* name;
  const char* help;
  bool needs_state;
  void (*declare)(CLI::App& sub, Args& args);
  int (*run)(Call& call);
};

void no_options(CLI::App&, Args&) {}

const Command kCommands[] = {
    {"info", "shape, parameters and counters", false, no_options, info},
    {"wires", "each wire's action and value for a state", true, no_options, wires},
    {"q", "interpolated Q(x, u)", true,
     [](CLI::App& sub, Args& a) { sub.add_option("--action", a.action_text, "action, comma-separated")->required(); }, q},
    {"policy", "greedy action and its value", true, no_options, policy},
    {"sweep", "policy along one state component (CSV)", true,
     [](CLI::App& sub, Args& a) {
       sub.add_option("--component", a.component, "index of the state component to vary")->required();
       sub.add_option("--from", a.from, "first value");
       sub.add_option("--to", a.to, "last value");
       sub.add_option("--steps", a.steps, "number of points")->check(CLI::Range(2, 100000));
     },
     sweep},
    {"accel", "joint acceleration of a 1-joint, 1-axis hydra controller over synthesised states (Figs 7.19, 7.22; CSV)",
     false,
     [](CLI::App& sub, Args& a) {
       sub.add_option("--vary", a.vary,
                      "joint: the joint position varies (Fig 7.19); target: the target's image position (Fig 7.22)")
           ->check(CLI::IsMember({"joint", "target"}));
       sub.add_option("--joint-limit", a.joint_limit, "rad that the state's joint angle 1 stands for")
           ->capture_default_str();
       sub.add_option("--joint-speed", a.joint_speed,
                      "rad/s of a command of 1, the run's (wirefit-sim's summary.json: hydra.joint_speed; the plant's "
                      "default 0.75)")
           ->required()
           ->check(CLI::PositiveNumber);
       sub.add_option("--period", a.period, "s between actions")->capture_default_str();
       sub.add_option("--half-width", a.half_width, "pixels that the state's image error 1 stands for")
           ->capture_default_str();
       sub.add_option("--steps", a.steps, "number of points")->check(CLI::Range(2, 100000));
     },
     accel},
    {"surface", "Q over a grid of the first two action components (CSV)", true,
     [](CLI::App& sub, Args& a) {
       sub.add_option("--steps", a.steps, "grid points per action component")->check(CLI::Range(2, 10000));
     },
     surface},
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wirefit-inspect: analyse a wirefit weight snapshot"};
  app.require_subcommand(1);
  Args args;
  std::vector<std::pair<const Command*, CLI::App*>> subs;
  for (const Command& c : kCommands) {
    CLI::App* sub = app.add_subcommand(c.name, c.help);
    sub->add_option("snapshot", args.path, "snapshot file")->required()->check(CLI::ExistingFile);
    sub->add_flag("--json", args.json, "print JSON");
    if (c.needs_state) sub->add_option("--state", args.state_text, "state, comma-separated")->required();
    c.declare(*sub, args);
    subs.emplace_back(&c, sub);
  }
  if (const auto status = wirefit::parse_command_line(app, argc, argv, kBadArguments)) return *status;
  const Command* chosen = nullptr;
  for (const auto& [c, sub] : subs) {
    if (sub->parsed()) chosen = c;
  }

  wirefit::Snapshot snapshot;
  if (const auto e = wirefit::load_snapshot(args.path, snapshot); e != wirefit::SnapshotError::ok) {
    std::fprintf(stderr, "wirefit-inspect: cannot load %s: %s\n", args.path.c_str(),
                 std::string(wirefit::to_string(e)).c_str());
    return kBadSnapshot;
  }
  std::unique_ptr<wirefit::Learner> learner;
  try {
    learner = std::make_unique<wirefit::Learner>(static_cast<int>(snapshot.state_size),
                                                 static_cast<int>(snapshot.action_size),
                                                 wirefit::without_replay(snapshot.parameters));
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "wirefit-inspect: snapshot parameters unusable: %s\n", e.what());
    return kBadSnapshot;
  }
  if (learner->restore(snapshot) != wirefit::SnapshotError::ok) {
    std::fprintf(stderr, "wirefit-inspect: snapshot does not fit its own shape\n");
    return kBadSnapshot;
  }
  std::vector<double> state, action;
  try {
    if (chosen->needs_state) state = parse_vector(args.state_text);
    if (!args.action_text.empty()) action = parse_vector(args.action_text);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wirefit-inspect: bad vector: %s\n", e.what());
    return kBadArguments;
  }
  Call call{args, *learner, snapshot, std::move(state), action};
  return chosen->run(call);
}
