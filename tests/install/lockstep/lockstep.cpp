// An integrator's loop on the installed library: Gymnasium's Pendulum-v1
// written here (not wirefit's), learned with the client's defaults, one
// experience and one set of weights per step (lockstep). Every action is
// printed as a hexadecimal float, so that two runs compare bit for bit:
// in process, and through `wirefit-server --budgeted`.
//
//   lockstep STEPS SEED [ADDRESS KEY_FILE SERVER_PUBLIC_KEY_FILE]
#include <wirefit/client.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <string>

int main(int argc, char** argv) {
  if (argc != 3 && argc != 6) {
    std::fprintf(stderr, "usage: lockstep STEPS SEED [ADDRESS KEY_FILE SERVER_PUBLIC_KEY_FILE]\n");
    return 2;
  }
  const long steps = std::atol(argv[1]);
  wirefit::ClientOptions options;
  options.state_size = 3;   // cos, sin, angular velocity
  options.action_size = 1;  // torque / 2
  options.parameters.seed = std::strtoull(argv[2], nullptr, 10);
  options.local.thinks_per_experience = options.parameters.thinks;
  if (argc == 6) {
    options.servers = {argv[3]};
    // The robot's key for its session (wirefit-keygen --robot 1), and the server's public key it
    // pins (wirefit-keygen --deployment).
    wirefit::proto::Key key{}, server_key{};
    std::string problem = wirefit::proto::read_key_file(argv[4], key);
    if (problem.empty()) problem = wirefit::proto::read_public_key_file(argv[5], server_key);
    if (!problem.empty()) {
      std::fprintf(stderr, "lockstep: %s\n", problem.c_str());
      return 2;
    }
    options.key = key;
    options.server_public_key = server_key;
  }
  wirefit::Client client(options);
  if (!client.wait_for_server(std::chrono::seconds(20))) {
    std::fprintf(stderr, "lockstep: no server answered\n");
    return 1;
  }

  std::mt19937_64 rng(options.parameters.seed);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi), speed(-1.0, 1.0);
  double theta = 0.0, omega = 0.0, episode_return = 0.0;
  for (long t = 0; t < steps; ++t) {
    if (t % 200 == 0) {
      if (t > 0) std::printf("return %.3f\n", episode_return);
      theta = angle(rng);
      omega = speed(rng);
      episode_return = 0.0;
    }
    const double state[3] = {std::cos(theta), std::sin(theta), omega};
    double action[1] = {0.0};
    if (client.act(state, action) != wirefit::Status::ok) return 1;
    const double u = 2.0 * std::clamp(action[0], -1.0, 1.0);
    const double wrapped = std::remainder(theta, 2.0 * std::numbers::pi);
    const double reward = -(wrapped * wrapped + 0.1 * omega * omega + 0.001 * u * u);
    omega = std::clamp(omega + (3.0 * 10.0 / 2.0 * std::sin(theta) + 3.0 * u) * 0.05, -8.0, 8.0);
    theta += omega * 0.05;
    episode_return += reward;
    const double next[3] = {std::cos(theta), std::sin(theta), omega};
    // An episode's end is a time limit, not a terminal state: its last transition is learned as any.
    if (client.learn({state, action, next, reward}) == wirefit::Status::ok &&
        !client.wait_for_weights(std::chrono::seconds(20))) {
      std::fprintf(stderr, "lockstep: no weights after step %ld\n", t);
      return 1;
    }
    std::printf("%a\n", action[0]);
  }
  const wirefit::ClientStats s = client.stats();
  std::fprintf(stderr, "lockstep: %ld steps %s, learned %llu\n", steps, s.remote ? "remote" : "in process",
               static_cast<unsigned long long>(s.learned));
  return 0;
}
