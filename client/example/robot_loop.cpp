// A robot's control loop embedding wirefit::Client: a 1-D plant (Appendix A,
// dp/dt = 0.2u) that must hold a target, learned while it runs.
//
//   robot_loop [STEPS] [udp://HOST:PORT KEY_FILE SERVER_PUBLIC_KEY_FILE]   without a server it learns in process
#include <wirefit/client.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

int main(int argc, char** argv) {
  const long steps = argc > 1 ? std::atol(argv[1]) : 4000;
  wirefit::ClientOptions options;
  options.state_size = 2;   // position error, velocity
  options.action_size = 1;  // velocity command
  options.filter.max_change = 1.0;  // §5.4: limit how fast the command may change
  // The plant here is simulated and runs far faster than real time, so let
  // thinking keep pace with it: a fixed number of replays per experience
  // (with a server, run it --budgeted). A real robot leaves both out.
  options.parameters.thinks = 200;
  options.local.thinks_per_experience = options.parameters.thinks;
  if (argc > 2) {
    options.servers = {argv[2]};
    // This robot's own key, for its session (ClientOptions::session, 1 here: `wirefit-keygen --robot 1
    // --master DIR/master.key robot-1.key`, derived from the server's --key), and the public key of
    // the server's signing key (its --signing-key), which it pins so that no other holder of the
    // session's key can drive it (`wirefit-keygen --deployment DIR` makes DIR/signing.key.pub).
    wirefit::proto::Key key{}, server_key{};
    std::string problem = argc > 4 ? wirefit::proto::read_key_file(argv[3], key) : "give KEY_FILE SERVER_PUBLIC_KEY_FILE";
    if (problem.empty()) problem = wirefit::proto::read_public_key_file(argv[4], server_key);
    if (!problem.empty()) {
      std::fprintf(stderr, "robot_loop: %s\n", problem.c_str());
      return 2;
    }
    options.key = key;
    options.server_public_key = server_key;
  }
  wirefit::Client client(options);

  std::mt19937 rng(1);
  std::uniform_real_distribution<double> jump(-1.0, 1.0);
  double position = 0.0, target = 0.5, velocity = 0.0, late_error = 0.0;
  double state[2] = {target - position, velocity};
  for (long t = 0; t < steps; ++t) {
    double action[1] = {0.0};
    if (client.act(state, action) != wirefit::Status::ok) return 1;  // never happens with finite states
    velocity = 0.2 * action[0];            // Appendix A: dp/dt = 0.2u
    position = std::clamp(position + velocity * 0.5, -1.0, 1.0);  // 0.5 s period; a 2-unit track
    const bool jumped = t % 50 == 49;      // a new target: an irrelevant transition (§5.1)
    if (jumped) target = jump(rng);
    const double next[2] = {target - position, velocity};
    const double reward = -0.9 * std::abs(next[0]) - 0.1 * std::abs(velocity);
    if (client.learn({state, action, next, reward, false, false, jumped}) == wirefit::Status::ok) {
      client.wait_for_weights();  // simulated plant only (see above)
    }
    state[0] = next[0];
    state[1] = next[1];
    if (t >= steps - 500) late_error += std::abs(next[0]) / 500.0;
  }
  const wirefit::ClientStats s = client.stats();
  std::printf("robot_loop: %ld steps, mean |error| over the last 500 %.3f, learned %llu, %s\n", steps,
              late_error, static_cast<unsigned long long>(s.learned), s.remote ? "remote" : "in process");
  // Doing nothing leaves a mean error of about 0.5 for targets uniform in [-1, 1].
  return late_error < 0.25 ? 0 : 3;
}
