// wirefit::Client on its own: error codes, the safety filter and vetoes
// (§5.4), starting from a snapshot, and the in-process and remote forms
// acting identically on the same weights.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <limits>

#include "../support/eventually.hpp"
#include "../support/keys.hpp"
#include "wirefit/client.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/server/server.hpp"
#include "wirefit/proto/snapshot.hpp"

#include <nlohmann/json.hpp>
#include <thread>

namespace wirefit {
namespace {

// A think server in this process on a loopback port, one think thread, no HTTP;
// `budgeted` thinks exactly `thinks` per experience (lockstep clients).
server::ServerOptions loopback_server(bool budgeted = false) {
  server::ServerOptions so;
  so.budgeted = budgeted;
  so.key = wirefit::testing::test_key();
  so.listen = "127.0.0.1:0";
  so.http = "";
  so.think_threads = 1;
  return so;
}

// Unscaled (ScalingMode::none), so that it thinks from its first experience.
ClientOptions options(int state = 3, int action = 2) {
  ClientOptions o;
  o.parameters.scaling.mode = ScalingMode::none;
  o.state_size = state;
  o.action_size = action;
  o.parameters.thinks = 5;
  o.parameters.replay_capacity = 1000;
  return o;
}

// options() for `session` of the in-process server `server`, keyed.
ClientOptions remote_options(const server::Server& server, std::uint32_t session, int state, int action) {
  ClientOptions o = options(state, action);
  o.servers = {"udp://127.0.0.1:" + std::to_string(server.udp_port())};
  o.key = wirefit::testing::robot_key(session);
  o.unpinned = true;  // this server does not sign
  o.session = session;
  return o;
}

TEST(Client, BadInputGetsItsErrorCodeAndChangesNothing) {
  ClientOptions o = options();
  o.state_limits.lower = {-2, -2, -2};
  o.state_limits.upper = {2, 2, 2};
  Client c(o);
  std::vector<double> action{0.25, 0.25};
  const std::vector<double> good{0.1, 0.2, 0.3};
  EXPECT_EQ(c.act(std::vector<double>{0.1, 0.2}, action), Status::wrong_size);
  EXPECT_EQ(c.act(std::vector<double>{0.1, NAN, 0.3}, action), Status::not_finite);
  EXPECT_EQ(c.act(std::vector<double>{0.1, 0.2, 3.0}, action), Status::out_of_limits);
  EXPECT_EQ(c.act(good, std::span<double>(action).first(1)), Status::wrong_size);
  EXPECT_EQ(action, (std::vector<double>{0.25, 0.25}));
  EXPECT_EQ(c.stats().act_errors, 3u);
  const std::vector<double> a{0.5, -0.5};
  EXPECT_EQ(c.learn({good, a, std::vector<double>{0.1, INFINITY, 0.0}, 0.0}), Status::not_finite);
  EXPECT_EQ(c.learn({good, std::vector<double>{1.5, 0.0}, good, 0.0}), Status::action_out_of_range);
  EXPECT_EQ(c.learn({good, a, good, std::numeric_limits<double>::quiet_NaN()}), Status::not_finite);
  EXPECT_EQ(c.learn({good, a, good, 0.0, false, true}), Status::invalid_data);
  EXPECT_EQ(c.learn({good, a, good, 0.0, false, false, true}), Status::irrelevant);
  EXPECT_EQ(c.learn({good, a, good, 0.0}), Status::ok);
  const ClientStats s = c.stats();
  EXPECT_EQ(s.learned, 1u);
  EXPECT_EQ(s.rejected[static_cast<int>(Status::not_finite)], 2u);
  EXPECT_EQ(s.rejected[static_cast<int>(Status::action_out_of_range)], 1u);
  EXPECT_EQ(s.rejected[static_cast<int>(Status::invalid_data)], 1u);
  EXPECT_EQ(s.rejected[static_cast<int>(Status::irrelevant)], 1u);
}

// The servers' scheme chooses the transport (one per client); what it cannot
// use is refused at construction with the reason.
TEST(Client, TheServersSchemeChoosesTheTransportAndTheRestIsRefused) {
  auto refusal = [](std::vector<std::string> servers) {
    ClientOptions o = options();
    o.servers = std::move(servers);
    o.key = wirefit::testing::test_key();
    o.unpinned = true;  // this server does not sign
    try {
      Client c(o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(refusal({"dds://0/lab", "dds://0/other"}).find("joins one dds:// partition"), std::string::npos);
  EXPECT_NE(refusal({"dds://999/lab"}).find("domain"), std::string::npos) << refusal({"dds://999/lab"});
  EXPECT_NE(refusal({"dds://0/a*b"}).find("partition"), std::string::npos);
  EXPECT_NE(refusal({"mem://a", "mem://b"}).find("joins one mem:// partition"), std::string::npos);
  EXPECT_EQ(refusal({"mem://TheServersScheme"}), "accepted");  // a bus: its servers are found, none yet
  EXPECT_NE(refusal({"udp://127.0.0.1:7700", "dds://0/lab"}).find("use two transports"), std::string::npos);
  EXPECT_NE(refusal({"127.0.0.1:7700"}).find("is not SCHEME://ADDRESS"), std::string::npos);
  EXPECT_NE(refusal({"tcp://127.0.0.1:7700"}).find("unknown scheme 'tcp'"), std::string::npos);
  EXPECT_NE(refusal({"udp://127.0.0.1"}).find("is not HOST:PORT"), std::string::npos);  // the UDP transport's own check
  EXPECT_EQ(refusal({"udp://127.0.0.1:7700", "udp://127.0.0.1:7701"}), "accepted");
}

TEST(Client, BadOptionsAreRefusedAtConstruction) {
  ClientOptions o = options();
  o.filter.lower = {-0.5};
  o.filter.upper = {0.5};
  EXPECT_THROW(Client{o}, std::invalid_argument);  // one limit for two actions
  o = options();
  o.filter.max_change = -1;
  EXPECT_THROW(Client{o}, std::invalid_argument);
  o = options();
  o.servers = {"tcp://127.0.0.1:1"};
  o.key = wirefit::testing::test_key();
  o.unpinned = true;  // this server does not sign
  EXPECT_THROW(Client{o}, std::invalid_argument);
  o = options();
  o.initial_snapshot = "/nonexistent/weights.wfs";
  EXPECT_THROW(Client{o}, std::runtime_error);
  o = options();
  o.parameters.gamma = 1.0;
  EXPECT_THROW(Client{o}, std::invalid_argument);
  o = options();
  o.max_datagram = 40;  // cannot hold one experience
  EXPECT_THROW(Client{o}, std::invalid_argument);
  // PROTOCOL.md §8: a remote client needs the session's key or an explicit insecure, not both.
  o = options();
  o.servers = {"udp://127.0.0.1:9"};
  EXPECT_THROW(Client{o}, std::invalid_argument);
  o.key = wirefit::testing::test_key();
  o.unpinned = true;  // this server does not sign
  o.insecure = true;
  EXPECT_THROW(Client{o}, std::invalid_argument);
  o.key.reset();
  o.unpinned = false;
  EXPECT_NO_THROW(Client{o});
  o = options();
  o.insecure = false;  // in process no key is needed
  EXPECT_NO_THROW(Client{o});
}

// PROTOCOL.md §8: every robot of a session holds its key, so a keyed remote robot pins its
// server's public key or says, explicitly, that it does not; the two exclude each other, and
// neither means anything without the key.
TEST(Client, AKeyedRobotPinsItsServerOrSaysItDoesNot) {
  const auto refusal = [](const ClientOptions& o) {
    try {
      Client c(o);
      return std::string(c.stats().pinned ? "accepted, pinned" : "accepted, unpinned");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
  };
  ClientOptions o = options();
  o.servers = {"udp://127.0.0.1:9"};
  o.key = wirefit::testing::test_key();
  EXPECT_NE(refusal(o).find("pins its server's public key"), std::string::npos) << refusal(o);
  o.server_public_key = proto::signing_key_from_seed(proto::random_key()).public_key;
  EXPECT_EQ(refusal(o), "accepted, pinned");
  o.unpinned = true;
  EXPECT_NE(refusal(o).find("exclude each other"), std::string::npos);
  o.server_public_key.reset();
  EXPECT_EQ(refusal(o), "accepted, unpinned");
  o.key.reset();
  o.insecure = true;
  EXPECT_NE(refusal(o).find("needs the session's key"), std::string::npos);
  o.unpinned = false;
  o.server_public_key = proto::signing_key_from_seed(proto::random_key()).public_key;
  EXPECT_NE(refusal(o).find("needs the session's key"), std::string::npos);
  o = options();  // in process nothing is pinned, and nothing needs to be
  EXPECT_EQ(refusal(o), "accepted, unpinned");
}

TEST(Client, SafetyFilterLimitsAndRateLimitsWhatIsExecuted) {
  ClientOptions o = options();
  o.parameters.exploration.kind = ExplorationKind::uniform;
  o.parameters.exploration.probability = 1.0;  // random actions: the filter has work to do
  o.filter.lower = {-0.3, 0.0};
  o.filter.upper = {0.3, 0.5};
  o.filter.max_change = 0.1;
  Client c(o);
  const std::vector<double> state{0.1, 0.2, 0.3};
  std::vector<double> action(2), previous;
  int filtered = 0;
  for (int i = 0; i < 200; ++i) {
    ClientActResult r;
    ASSERT_EQ(c.act(state, action, &r), Status::ok);
    const auto proposed = c.last_proposed();
    for (int k = 0; k < 2; ++k) {
      EXPECT_GE(action[k], o.filter.lower[k]);
      EXPECT_LE(action[k], o.filter.upper[k]);
      if (!previous.empty()) {
        EXPECT_LE(std::abs(action[k] - previous[k]), 0.1 + 1e-12);
      }
    }
    const bool changed = action[0] != proposed[0] || action[1] != proposed[1];
    EXPECT_EQ(r.filtered, changed);
    filtered += changed;
    previous = action;
  }
  EXPECT_GT(filtered, 100);
  EXPECT_EQ(c.stats().filtered, static_cast<std::uint64_t>(filtered));
  // A new episode: the first action is only limited, not rate-limited.
  c.reset_filter();
  ASSERT_EQ(c.act(state, action), Status::ok);
}

TEST(Client, VetoLearnsBothTheActualAndTheProposedAction) {
  Client c(options());
  const std::vector<double> x{0.1, 0.2, 0.3}, next{0.2, 0.2, 0.2};
  const std::vector<double> proposed{0.9, 0.0}, actual{0.0, 0.0};
  EXPECT_EQ(c.learn_vetoed({x, proposed, actual, next, 0.5, -0.5}), Status::ok);
  EXPECT_EQ(c.stats().learned, 2u);  // Eq 5.1 and Eq 5.4
  EXPECT_EQ(c.stats().vetoes, 1u);
  const std::vector<double> bad{NAN, 0.0};
  EXPECT_EQ(c.learn_vetoed({x, bad, actual, next, 0.5, -0.5}), Status::not_finite);
  EXPECT_EQ(c.learn_vetoed({x, proposed, actual, next, 0.5, NAN}), Status::not_finite);
  EXPECT_EQ(c.stats().learned, 2u);  // a refusal learns neither
  EXPECT_EQ(c.stats().vetoes, 1u);
}

TEST(Client, InProcessAndRemoteActIdenticallyOnTheSameWeights) {
  ClientOptions o = options(7, 2);
  Client local(o);
  o.servers = {"udp://127.0.0.1:9"};  // nobody there: acts on the initial weights
  o.key = wirefit::testing::test_key();
  o.unpinned = true;  // this server does not sign
  Client remote(o);
  EXPECT_TRUE(remote.remote());
  EXPECT_FALSE(local.remote());
  EXPECT_EQ(local.snapshot().weights, remote.snapshot().weights);
  const std::vector<double> state{0.1, -0.2, 0.3, 0.0, 0.5, -0.5, 0.2};
  std::vector<double> a(2), b(2);
  for (int i = 0; i < 100; ++i) {  // same weights and the same exploration stream
    ASSERT_EQ(local.act(state, a), Status::ok);
    ASSERT_EQ(remote.act(state, b), Status::ok);
    ASSERT_EQ(a, b) << i;
  }
  EXPECT_FALSE(remote.wait_for_server(std::chrono::milliseconds(50)));
  EXPECT_FALSE(remote.stats().server_alive);
}

// The learned policy without exploration, in process and remote: the
// learner's greedy action on the same weights, whatever the exploration;
// the safety filter still applies; bad input changes nothing.
TEST(Client, GreedyIsThePolicyWithoutExploration) {
  ClientOptions o = options(7, 2);
  o.parameters.exploration.probability = 1.0;  // act explores every time
  LearnerParameters p = o.parameters;
  Learner reference(7, 2, without_replay(p));  // the client's initial weights
  const std::vector<double> state{0.1, -0.2, 0.3, 0.0, 0.5, -0.5, 0.2};
  std::vector<double> expected(2);
  ASSERT_EQ(reference.greedy(state, expected), Status::ok);
  for (bool remote : {false, true}) {
    ClientOptions c = o;
    if (remote) c.servers = {"udp://127.0.0.1:9"};
    c.key = wirefit::testing::test_key();
    c.unpinned = true;  // this server does not sign
    Client client(c);
    std::vector<double> a(2), explored(2);
    ClientActResult r;
    ASSERT_EQ(client.greedy(state, a, &r), Status::ok);
    EXPECT_EQ(a, expected) << remote;
    EXPECT_FALSE(r.explored);
    ASSERT_EQ(client.act(state, explored), Status::ok);
    EXPECT_NE(explored, expected) << remote;  // uniform exploration replaced the action
    EXPECT_EQ(client.stats().acts, 1u);       // greedy is not counted as an act
    std::vector<double> wrong(3, 7.0);
    EXPECT_EQ(client.greedy(state, wrong), Status::wrong_size);
    EXPECT_EQ(wrong, std::vector<double>(3, 7.0));
    std::vector<double> untouched(2, 7.0);
    EXPECT_EQ(client.greedy(std::vector<double>(7, std::nan("")), untouched), Status::not_finite);
    EXPECT_EQ(untouched, std::vector<double>(2, 7.0));
  }
  // The safety filter limits the greedy action too.
  o.filter.lower = {-0.01, -0.01};
  o.filter.upper = {0.01, 0.01};
  Client filtered(o);
  std::vector<double> a(2);
  ClientActResult r;
  ASSERT_EQ(filtered.greedy(state, a, &r), Status::ok);
  EXPECT_LE(std::fabs(a[0]), 0.01);
  EXPECT_LE(std::fabs(a[1]), 0.01);
  EXPECT_EQ(r.filtered, std::fabs(expected[0]) > 0.01 || std::fabs(expected[1]) > 0.01);
}

TEST(Client, StartsFromASavedSnapshot) {
  LearnerParameters p = options(7, 2).parameters;
  p.seed = 99;
  Learner trained(7, 2, p);
  const Snapshot saved = trained.snapshot();
  const auto path = (std::filesystem::temp_directory_path() / "wirefit-client-start.wfs").string();
  ASSERT_EQ(save_snapshot(path, saved), SnapshotError::ok);
  Learner reference(7, 2, p);
  ASSERT_EQ(reference.restore(saved), SnapshotError::ok);
  const std::vector<double> state(7, 0.1);
  std::vector<double> action(2), expected(2);
  ASSERT_EQ(reference.greedy(state, expected), Status::ok);
  for (bool remote : {false, true}) {
    ClientOptions o = options(7, 2);
    o.initial_snapshot = path;
    o.parameters.exploration.kind = ExplorationKind::none;
    if (remote) o.servers = {"udp://127.0.0.1:9"};
    o.key = wirefit::testing::test_key();
    o.unpinned = true;  // this server does not sign
    Client c(o);
    EXPECT_EQ(c.snapshot().weights, saved.weights) << remote;
    ASSERT_EQ(c.act(state, action), Status::ok);
    EXPECT_EQ(action, expected) << remote;
  }
  ClientOptions wrong = options(7, 2);
  wrong.parameters.hidden = 4;
  wrong.initial_snapshot = path;
  EXPECT_THROW(Client{wrong}, std::runtime_error);
  std::filesystem::remove(path);
}

// A robot saves the weights it learned with Client::save_weights and starts
// from them again with initial_snapshot: the same greedy actions, the same
// scaling; an unwritable path is an error and writes nothing.
TEST(Client, SavesTheWeightsItLearnedAndStartsFromThemAgain) {
  ClientOptions o;
  o.state_size = 2;
  o.action_size = 1;
  o.parameters.scaling.experiences = 50;
  o.local.thinks_per_experience = o.parameters.thinks;
  Client learner(o);
  std::vector<double> x{0.3, -0.2}, u(1);
  for (int t = 0; t < 300; ++t) {
    ASSERT_EQ(learner.act(x, u), Status::ok);
    const std::vector<double> next{0.9 * x[0] + 0.1 * u[0], 3.0 * std::sin(0.1 * t)};
    if (learner.learn({x, u, next, -std::abs(next[0])}) == Status::ok) learner.wait_for_weights();
    x = next;
  }
  const auto path = (std::filesystem::temp_directory_path() / "wirefit-client-saved.wfs").string();
  ASSERT_EQ(learner.save_weights(path), SnapshotError::ok);
  EXPECT_EQ(learner.save_weights("/nonexistent/dir/w.wfs"), SnapshotError::io_error);
  const Snapshot saved = learner.snapshot();
  EXPECT_TRUE(saved.scaling_fixed);
  ClientOptions again = o;
  again.initial_snapshot = path;
  Client restarted(again);
  EXPECT_EQ(restarted.snapshot().weights, saved.weights);
  EXPECT_EQ(restarted.snapshot().state_scale, saved.state_scale);
  EXPECT_EQ(restarted.snapshot().reward_scale, saved.reward_scale);
  for (const std::vector<double>& probe : {std::vector<double>{0.1, 0.5}, std::vector<double>{-0.7, 2.0}}) {
    std::vector<double> a(1), b(1);
    ASSERT_EQ(learner.greedy(probe, a), Status::ok);
    ASSERT_EQ(restarted.greedy(probe, b), Status::ok);
    EXPECT_EQ(a, b);
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace wirefit

namespace wirefit {
namespace {

// The server shares its think threads fairly: two sessions with the same
// load get about the same number of replays while both are thinking. The
// counts are compared over the same stretch of thinking (after both
// sessions have stored everything), so a session's head start and the
// machine's load do not enter; the stretch is long enough that reading the
// two counters a few milliseconds apart cannot tilt the ratio.
TEST(Server, ThinkingIsSharedFairlyAcrossSessions) {
  server::ServerOptions so = loopback_server();
  so.think_cap = ThinkOptions::unlimited;  // thinking as fast as the cores allow, shared
  server::Server server(so);
  server.start();
  std::vector<std::unique_ptr<Client>> clients;
  for (std::uint32_t session : {21u, 22u}) {
    ClientOptions o = remote_options(server, session, 3, 1);
    // The thesis's learner: a think is one cheap replay, so that 400,000 come quickly even under
    // a sanitizer (the sharing is the scheduler's, whatever the learner).
    o.parameters = LearnerParameters{};
    o.parameters.thinks = 5;
    o.parameters.replay_capacity = 1000;
    clients.push_back(std::make_unique<Client>(o));
    ASSERT_TRUE(clients.back()->wait_for_server(std::chrono::seconds(5)));
    const std::vector<double> s{0.1, 0.2, 0.3}, a{0.5};
    for (int i = 0; i < 200; ++i) ASSERT_EQ(clients.back()->learn({s, a, s, -0.1}), Status::ok);
  }
  auto thinks = [&] {
    const auto status = nlohmann::json::parse(server.status());
    std::array<double, 3> t{0, 0, 0};  // session 21, session 22, stored in both
    if (status["sessions"].size() != 2) return t;
    for (const auto& session : status["sessions"]) {
      const std::size_t i = session["session"] == 21 ? 0 : 1;
      t[i] = session["replays"].get<double>();
      t[2] += session["stored"].get<double>();
    }
    return t;
  };
  ASSERT_TRUE(testing::eventually(std::chrono::seconds(30), [&] { return thinks()[2] == 400; }));
  const auto start = thinks();
  std::array<double, 3> end{};
  // A bound on the wait, not a speed requirement: it ends as soon as the thinks are done.
  ASSERT_TRUE(testing::eventually(std::chrono::seconds(600), [&] {
    end = thinks();
    return end[0] - start[0] + end[1] - start[1] >= 400000;
  }));
  server.stop();
  const double a = end[0] - start[0], b = end[1] - start[1];
  EXPECT_GT(a, 100000);
  EXPECT_GT(b, 100000);
  EXPECT_LT(std::max(a, b) / std::min(a, b), 1.2) << a << " vs " << b;
}

}  // namespace
}  // namespace wirefit

namespace wirefit {
namespace {

std::uint64_t session_field(const server::Server& s, const char* field) {
  const auto status = nlohmann::json::parse(s.status());
  return status["sessions"].empty() ? 0 : status["sessions"][0][field].get<std::uint64_t>();
}

// A flood far beyond what the server stores: every experience the server
// accepted is either stored or counted as dropped from its bounded queue,
// and everything the client was given is sent or counted as dropped.
TEST(Server, AFloodIsBoundedAndEveryExperienceIsAccountedFor) {
  server::ServerOptions so = loopback_server();
  so.queue_capacity = 32;  // tiny, so that the flood overruns it
  server::Server server(so);
  server.start();
  ClientOptions o = remote_options(server, 1, 3, 1);
  o.queue_capacity = 1024;
  o.parameters.replay_capacity = 16;
  Client client(o);
  ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(5)));
  const std::vector<double> s{0.1, 0.2, 0.3}, a{0.5};
  constexpr int kFlood = 200000;
  for (int i = 0; i < kFlood; ++i) ASSERT_EQ(client.learn({s, a, s, -0.1}), Status::ok);
  // Settle: the client has sent what it kept, the server has stored or dropped what it accepted.
  std::uint64_t accepted = 0, stored = 0, dropped = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  do {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    accepted = session_field(server, "experiences");
    stored = session_field(server, "stored");
    dropped = session_field(server, "queue_dropped");
  } while ((stored + dropped != accepted ||
            client.stats().experiences_sent + client.stats().queue_dropped != client.stats().learned) &&
           std::chrono::steady_clock::now() < until);
  // The session's replay buffer keeps 16; the rest were overwritten, and counted.
  const std::uint64_t overwritten = session_field(server, "replay_overwritten");
  const ClientStats c = client.stats();
  server.stop();
  EXPECT_GT(stored, 16u);
  EXPECT_EQ(overwritten, stored - 16u);
  EXPECT_EQ(c.learned, static_cast<std::uint64_t>(kFlood));
  EXPECT_EQ(c.experiences_sent + c.queue_dropped, c.learned);  // the client's account
  EXPECT_LE(accepted, c.experiences_sent);
  EXPECT_GT(accepted, 0u);
  EXPECT_EQ(stored + dropped, accepted);                        // the server's account
  std::printf("flood: client dropped %llu, sent %llu; server accepted %llu, stored %llu, dropped %llu\n",
              static_cast<unsigned long long>(c.queue_dropped), static_cast<unsigned long long>(c.experiences_sent),
              static_cast<unsigned long long>(accepted), static_cast<unsigned long long>(stored),
              static_cast<unsigned long long>(dropped));
}

// PROTOCOL.md §7 from the client's side: what every server has acknowledged as durable may leave
// the resend buffer; what the bounded buffer overwrites before that is counted, never silent.
TEST(Client, TheResendBufferIsBoundedAndWhatItOverwritesUnacknowledgedIsCounted) {
  server::ServerOptions so = loopback_server();
  server::Server server(so);
  server.start();
  const std::string live = "udp://127.0.0.1:" + std::to_string(server.udp_port());
  const std::vector<double> s{0.1, 0.2, 0.3}, a{0.5};
  {
    // One live server and one that never answers: nothing is durable at every server.
    ClientOptions o = options(3, 1);
    o.servers = {live, "udp://127.0.0.1:9"};
    o.key = wirefit::testing::robot_key(5);
    o.unpinned = true;  // this server does not sign
    o.session = 5;
    o.resend_capacity = 64;
    Client client(o);
    ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(5)));
    for (int i = 0; i < 1000; ++i) {
      ASSERT_EQ(client.learn({s, a, s, -0.1}), Status::ok);
      if (i % 50 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ASSERT_TRUE(testing::eventually(std::chrono::seconds(5), [&] { return client.stats().experiences_sent == 1000; }));
    const ClientStats c = client.stats();
    EXPECT_EQ(c.durable_acknowledged, 0u);
    EXPECT_EQ(c.unacknowledged, 1000u);
    EXPECT_EQ(c.unacknowledged_overwritten, 1000u - 64u);  // numbers 0..935 overwritten by 64..999
  }
  {
    // The live server alone (no data directory: it keeps what it received): all acknowledged.
    ClientOptions o = options(3, 1);
    o.servers = {live};
    o.key = wirefit::testing::robot_key(6);
    o.unpinned = true;  // this server does not sign
    o.session = 6;
    Client client(o);
    ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(5)));
    for (int i = 0; i < 500; ++i) ASSERT_EQ(client.learn({s, a, s, -0.1}), Status::ok);
    ASSERT_TRUE(testing::eventually(std::chrono::seconds(5), [&] {
      const ClientStats c = client.stats();
      return c.experiences_sent == 500 && c.durable_acknowledged == 500;
    }));
    EXPECT_EQ(client.stats().unacknowledged, 0u);
    EXPECT_EQ(client.stats().unacknowledged_overwritten, 0u);
  }
  server.stop();
}

// A wait_for_weights that times out (no server yet) does not change what the next call waits for:
// with a server, the next call returns only once every experience learned so far is in the applied
// weights. In process, the statistics carry a snapshot id and a weight age as the remote ones do.
TEST(Client, AWaitThatTimesOutDoesNotShortenTheNext) {
  server::ServerOptions so = loopback_server(true);
  server::Server server(so);
  server.start();
  ClientOptions o = remote_options(server, 7, 3, 1);
  Client client(o);
  ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(5)));
  const std::vector<double> s{0.1, 0.2, 0.3}, a{0.5};
  // A wait with no time to wait times out while the experiences are on their way (none is lost).
  std::uint64_t learned = 0;
  bool timed_out = false;
  for (int attempt = 0; attempt < 5 && !timed_out; ++attempt) {
    for (int i = 0; i < 20; ++i, ++learned) ASSERT_EQ(client.learn({s, a, s, -0.1}), Status::ok);
    timed_out = !client.wait_for_weights(std::chrono::milliseconds(0));
  }
  ASSERT_TRUE(timed_out);
  EXPECT_GE(client.stats().weight_wait_timeouts, 1u);
  for (int i = 0; i < 200; ++i, ++learned) ASSERT_EQ(client.learn({s, a, s, -0.1}), Status::ok);
  ASSERT_TRUE(client.wait_for_weights(std::chrono::seconds(10)));
  // The next wait waited for all of them: the applied weights were trained on every one.
  EXPECT_EQ(client.stats().stored, learned);
  server.stop();

  Client local(options(3, 1));
  for (int i = 0; i < 20; ++i) ASSERT_EQ(local.learn({s, a, s, -0.1}), Status::ok);
  ASSERT_TRUE(local.wait_for_weights());
  ASSERT_TRUE(testing::eventually(std::chrono::seconds(5), [&] { return local.stats().snapshot_id > 0; }));
  const ClientStats ls = local.stats();
  EXPECT_GE(ls.weights_age_seconds, 0.0);
  EXPECT_LT(ls.weights_age_seconds, 60.0);
}

}  // namespace
}  // namespace wirefit

namespace wirefit {
namespace {

// The experiences of the scaling tests: states up to 3 and -0.5 in size,
// rewards up to -8; `i` varies them.
void learn_scaled(Client& c, int i) {
  const double k = static_cast<double>(i % 7) / 7.0;
  const std::vector<double> s{3.0 * k, -0.5 * k}, n{-3.0 * (1 - k), 0.25}, a{0.5 - k};
  ASSERT_EQ(c.learn({s, a, n, -8.0 * k}), Status::ok);
}

// What a learner restored from `s` does in `state`: analysis sees what acting sees.
std::vector<double> restored_greedy(const Snapshot& s, const std::vector<double>& state) {
  LearnerParameters p = s.parameters;
  Learner twin(static_cast<int>(s.state_size), static_cast<int>(s.action_size), without_replay(p));
  EXPECT_EQ(twin.restore(s), SnapshotError::ok);
  std::vector<double> a(s.action_size);
  EXPECT_EQ(twin.greedy(state, a), Status::ok);
  return a;
}

// A client starts from client_parameters(): the modern learner's defaults
// (docs/EMBEDDING.md, "The client's defaults"), which differ from the thesis's set in
// the documented fields only.
TEST(Client, ItsDefaultsAreTheModernLearnersAndDifferFromTheThesisInTheDocumentedFieldsOnly) {
  const ClientOptions o;
  EXPECT_EQ(o.parameters, client_parameters());
  LearnerParameters p = client_parameters();
  EXPECT_EQ(p, modern_parameters());
  EXPECT_EQ(p.algorithm, Algorithm::modern);
  EXPECT_EQ(p.scaling.mode, ScalingMode::following);
  EXPECT_EQ(p.gamma, 0.99);
  EXPECT_EQ(p.advantage_k, 1.0);
  EXPECT_EQ(p.hidden, 64);
  EXPECT_EQ(p.modern.hidden2, 64);
  EXPECT_EQ(p.thinks, p.modern.batch);
  EXPECT_FALSE(p.reward_transform);
  EXPECT_EQ(p.exploration.kind, ExplorationKind::correlated);
  EXPECT_TRUE(p.modern.conditioned);
  EXPECT_TRUE(p.validate().empty()) << p.validate();
  const LearnerParameters thesis;
  p.algorithm = thesis.algorithm;
  p.scaling.mode = thesis.scaling.mode;
  p.gamma = thesis.gamma;
  p.advantage_k = thesis.advantage_k;
  p.hidden = thesis.hidden;
  p.thinks = thesis.thinks;
  p.reward_transform = thesis.reward_transform;
  p.smoothing = thesis.smoothing;
  p.init_scale = thesis.init_scale;
  p.wire_bound = thesis.wire_bound;
  p.exploration = thesis.exploration;
  p.divergence = thesis.divergence;
  p.modern.conditioned = thesis.modern.conditioned;
  p.modern.diversity = thesis.modern.diversity;
  p.modern.ascent = thesis.modern.ascent;
  EXPECT_EQ(p, thesis);
  // The thesis's learner as clients started it before, for comparison.
  LearnerParameters old = thesis_client_parameters();
  EXPECT_EQ(old.algorithm, Algorithm::thesis);
  EXPECT_EQ(old.gamma, 0.9);
}

// The client's defaults scale online (SignalScaling): the first 1,000
// experiences are watched, not replayed; then every replay they were owed
// is done, and the snapshot carries 1 / max |x_i| and 2 / max |r|.
TEST(Client, ItsDefaultsScaleOnlineAndOweTheWatchedExperiencesTheirThinks) {
  ClientOptions o;
  o.state_size = 2;
  o.action_size = 1;
  o.parameters.thinks = 3;
  o.local.thinks_per_experience = o.parameters.thinks;
  EXPECT_EQ(o.parameters.scaling.mode, ScalingMode::following);
  Client c(o);
  for (int i = 0; i < 999; ++i) learn_scaled(c, i);
  ASSERT_TRUE(c.wait_for_weights(std::chrono::seconds(30)));
  EXPECT_EQ(c.stats().replays, 0u);
  EXPECT_FALSE(c.snapshot().scaling_fixed);
  learn_scaled(c, 6);  // the 1,000th: k = 6/7
  ASSERT_TRUE(c.wait_for_weights(std::chrono::seconds(30)));
  EXPECT_EQ(c.stats().replays, 3000u);
  const Snapshot s = c.snapshot();
  ASSERT_TRUE(s.scaling_fixed);
  EXPECT_DOUBLE_EQ(s.reward_scale, 2.0 / (8.0 * 6.0 / 7.0));
  ASSERT_EQ(s.state_scale.size(), 2u);
  EXPECT_DOUBLE_EQ(s.state_scale[0], 1.0 / 3.0);   // |-3 (1 - 0)| of a next state
  EXPECT_DOUBLE_EQ(s.state_scale[1], 1.0 / (0.5 * 6.0 / 7.0));  // |-0.5 k| at k = 6/7
  EXPECT_EQ(s.state_offset, (std::vector<double>{0.0, 0.0}));
  const std::vector<double> state{1.5, -0.2};
  std::vector<double> acted(1);
  ASSERT_EQ(c.greedy(state, acted), Status::ok);
  EXPECT_EQ(acted, restored_greedy(s, state));
}

// Through a server: HELLO carries the scaling, the session's learner
// estimates it as the in-process one would, and the snapshots it pushes
// carry it to the client's acting.
TEST(Client, ThroughAServerTheScalingIsTheSessionsAndActingUsesIt) {
  server::ServerOptions so = loopback_server(true);
  server::Server server(so);
  server.start();
  ClientOptions o = remote_options(server, 41, 2, 1);
  o.parameters.scaling.mode = ScalingMode::online;
  o.parameters.scaling.experiences = 50;
  ClientOptions local = o;
  local.servers.clear();
  local.key.reset();
  local.local.thinks_per_experience = o.parameters.thinks;
  Client remote(o), in_process(local);
  ASSERT_TRUE(remote.wait_for_server(std::chrono::seconds(5)));
  for (int i = 0; i < 60; ++i) {
    learn_scaled(remote, i);
    learn_scaled(in_process, i);
    ASSERT_TRUE(remote.wait_for_weights(std::chrono::seconds(30)));
    ASSERT_TRUE(in_process.wait_for_weights(std::chrono::seconds(30)));
  }
  const Snapshot r = remote.snapshot(), l = in_process.snapshot();
  ASSERT_TRUE(r.scaling_fixed);
  EXPECT_EQ(r.reward_scale, l.reward_scale);
  EXPECT_EQ(r.state_scale, l.state_scale);
  EXPECT_EQ(r.weights, l.weights);  // budgeted: the same computation
  EXPECT_EQ(r.parameters.scaling, o.parameters.scaling);
  const std::vector<double> state{-2.0, 0.4};
  std::vector<double> acted(1);
  ASSERT_EQ(remote.greedy(state, acted), Status::ok);
  EXPECT_EQ(acted, restored_greedy(r, state));
  const auto status = nlohmann::json::parse(server.status());
  EXPECT_EQ(status["sessions"][0]["parameters"]["scaling"], "online");
  EXPECT_EQ(status["sessions"][0]["parameters"]["scaling_experiences"], 50);
  server.stop();
}

// A fixed scaling's state block reaches the server: its session trains on
// the user's offsets and scales, and a HELLO that would not fit is refused.
TEST(Client, AFixedScalingTravelsToTheServerAndMustFitAHello) {
  server::ServerOptions so = loopback_server(true);
  server::Server server(so);
  server.start();
  ClientOptions o = remote_options(server, 42, 2, 1);
  o.parameters.scaling.mode = ScalingMode::fixed;
  o.parameters.scaling.state_offset = {1.0, 0.0};
  o.parameters.scaling.state_scale = {0.5, 4.0};
  o.parameters.scaling.reward_scale = 0.25;
  Client remote(o);
  ASSERT_TRUE(remote.wait_for_server(std::chrono::seconds(5)));
  learn_scaled(remote, 3);
  ASSERT_TRUE(remote.wait_for_weights(std::chrono::seconds(30)));
  const Snapshot r = remote.snapshot();
  EXPECT_EQ(r.state_offset, o.parameters.scaling.state_offset);
  EXPECT_EQ(r.state_scale, o.parameters.scaling.state_scale);
  EXPECT_EQ(r.reward_scale, 0.25);
  const auto status = nlohmann::json::parse(server.status());
  EXPECT_EQ(status["sessions"][0]["parameters"]["state_scale"], nlohmann::json(o.parameters.scaling.state_scale));
  server.stop();

  ClientOptions wide = o;
  wide.state_size = 100;  // 1,600 bytes of state block
  wide.parameters.scaling.state_offset.assign(100, 0.0);
  wide.parameters.scaling.state_scale.assign(100, 1.0);
  EXPECT_THROW(Client{wide}, std::invalid_argument);
  wide.max_datagram = 4096;
  EXPECT_NO_THROW(Client{wide});
  wide.parameters.scaling.state_scale.assign(99, 1.0);  // one short of the state
  EXPECT_THROW(Client{wide}, std::invalid_argument);
}

}  // namespace
}  // namespace wirefit
