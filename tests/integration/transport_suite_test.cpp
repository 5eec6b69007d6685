// The behavioural client/server suite, run over every transport (issue 17):
// the in-process bus (servers in this process, no sockets; the suite
// ThreadSanitizer runs), UDP with a list of servers and Cyclone DDS, where
// the client finds its servers (both with wirefit-server processes, killed
// with SIGKILL). Every wait is bounded; every fleet has a bus or partition of
// its own, so tests running at once do not hear each other.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "harness.hpp"
#include "wirefit/server/server.hpp"
#include "wirefit/sim/boat_protocol.hpp"
#include "wirefit/sim/controllers.hpp"

namespace wirefit {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

enum class Carrier { mem, udp, dds };

std::string name_of(Carrier c) { return c == Carrier::mem ? "mem" : c == Carrier::udp ? "udp" : "dds"; }

// A bus or partition name no other test of any process uses.
std::string fresh_name() {
  static std::atomic<int> counter{0};
  return "t" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

struct ServerSetup {
  bool budgeted = false;
  int publish_ms = 20;
  double think_rate = 0;  // replays a second at most; 0: as many as it can
  std::uint64_t seed_offset = 0;
  bool pbt = false;  // population-based training towards the servers made before it (UDP) or the partition
};

/// Several think servers of one transport: wirefit-server processes (UDP,
/// DDS) or servers in this process on a bus (mem).
class Fleet {
 public:
  Fleet(Carrier carrier, int count, ServerSetup setup)
      : Fleet(carrier, std::vector<ServerSetup>(static_cast<std::size_t>(count), setup)) {}
  Fleet(Carrier carrier, const std::vector<ServerSetup>& setups) : carrier_(carrier), name_(fresh_name()) {
    for (const ServerSetup& setup : setups) {
      if (carrier == Carrier::mem) {
        server::ServerOptions o;
        o.listen = "";
        o.http = "";
        o.bus = name_;
        o.key = testing::test_key();
        o.think_threads = 1;
        o.budgeted = setup.budgeted;
        o.publish_interval = std::chrono::milliseconds(setup.publish_ms);
        o.think_rate = setup.think_rate;
        o.seed_offset = setup.seed_offset;
        if (setup.pbt) {
          o.pbt_peers = "mem://" + name_;
          o.pbt_interval = std::chrono::milliseconds(500);
        }
        auto s = std::make_unique<server::Server>(o);
        s->start();
        local_.push_back(std::move(s));
        processes_.emplace_back();
      } else {
        std::vector<std::string> args{"--think-threads", "1", "--publish-ms", std::to_string(setup.publish_ms)};
        if (setup.budgeted) args.push_back("--budgeted");
        if (setup.think_rate > 0) args.insert(args.end(), {"--think-rate", std::to_string(setup.think_rate)});
        if (setup.seed_offset > 0) args.insert(args.end(), {"--seed-offset", std::to_string(setup.seed_offset)});
        if (setup.pbt) {
          std::string peers;
          for (const std::string& url : servers()) peers += (peers.empty() ? "" : ",") + url;
          args.insert(args.end(), {"--pbt-peers", peers, "--pbt-interval-ms", "500"});
        }
        if (carrier == Carrier::dds) args.insert(args.end(), {"--dds", "0/" + name_});
        processes_.push_back(std::make_unique<testing::ServerProcess>(args));
        local_.emplace_back();
      }
    }
  }

  /// ClientOptions::servers: the list over UDP; over a bus, where to find them.
  std::vector<std::string> servers() const {
    if (carrier_ == Carrier::mem) return {"mem://" + name_};
    if (carrier_ == Carrier::dds) return {"dds://0/" + name_};
    std::vector<std::string> urls;
    for (const auto& p : processes_) urls.push_back(p->url());
    return urls;
  }

  std::size_t size() const { return processes_.size(); }
  /// Server i publishes every session now (Server::publish_now; a process: SIGUSR1), so that a test
  /// need not wait out a publish interval.
  void publish_now(std::size_t i) {
    if (local_[i]) local_[i]->publish_now();
    else if (processes_[i]) processes_[i]->child().signal(SIGUSR1);
  }
  bool alive(std::size_t i) const { return local_[i] != nullptr || processes_[i] != nullptr; }

  nlohmann::json status(std::size_t i) const {
    if (local_[i]) return nlohmann::json::parse(local_[i]->status());
    if (!processes_[i]) return {};
    const std::string body = testing::http_get(processes_[i]->http(), "/status");
    return body.empty() ? nlohmann::json{} : nlohmann::json::parse(body);
  }

  nlohmann::json session(std::size_t i, std::uint32_t id) const {
    const nlohmann::json s = status(i);
    if (s.contains("sessions")) {
      for (const auto& entry : s["sessions"]) {
        if (entry["session"] == id) return entry;
      }
    }
    return {};
  }

  /// The fleet member of this sender id; size() if none.
  std::size_t index_of(std::uint32_t sender) const {
    for (std::size_t i = 0; i < size(); ++i) {
      if (alive(i) && status(i).value("server_id", 0u) == sender) return i;
    }
    return size();
  }

  /// SIGKILL (processes); a server in this process is stopped and destroyed.
  void kill(std::size_t i) {
    if (local_[i]) {
      local_[i].reset();
    } else if (processes_[i]) {
      processes_[i]->child().signal(SIGKILL);
      processes_[i]->child().wait();
      processes_[i].reset();
    }
  }

 private:
  Carrier carrier_;
  std::string name_;
  std::vector<std::unique_ptr<server::Server>> local_;
  std::vector<std::unique_ptr<testing::ServerProcess>> processes_;
};

ClientOptions boat_sized(const Fleet& fleet, std::uint32_t session) {
  ClientOptions o = testing::keyed_client("", session, 7, 2);
  o.servers = fleet.servers();
  o.parameters.replay_capacity = 5000;
  o.parameters.divergence.mode = DivergenceMode::off;
  return o;
}

class Transports : public ::testing::TestWithParam<Carrier> {};

// 1. One client, three servers: every server gets the experiences, and the
// boat learns exactly as in process. Budgeted servers think the thesis's
// fixed replays per experience with the same seeds on the same experiences in
// the same order, so the followed server's weights, and the scores, are the
// in-process ones bit for bit.
TEST_P(Transports, OneClientWithThreeServersLearnsTheBoatAsInProcess) {
  Fleet fleet(GetParam(), 3, {.budgeted = true, .publish_ms = 20});
  sim::BoatProtocol protocol;
  protocol.targets = 12;
  const auto run = [&](const sim::Agent& agent) {
    LearnerParameters parameters;  // the thesis's (§4.4)
    parameters.seed = 1;
    sim::LearnerController learner(7, 2, parameters, nullptr, agent, {}, {});
    return sim::run_boat_protocol(learner, protocol, 1).score;
  };
  sim::Agent remote;
  remote.servers = fleet.servers();
  remote.session = 40;
  remote.key = testing::robot_key(40);
  remote.unpinned = true;  // this server does not sign
  const double through_servers = run(remote);
  const double in_process = run(sim::Agent{});
  EXPECT_EQ(through_servers, in_process);
  // Each of the 12 targets' 200 steps but its last is an experience (the next target starts afresh).
  // A server the client does not follow may still be storing the last datagrams when the run ends:
  // wait for the count it reports (not for a time), then check it exactly.
  for (std::size_t i = 0; i < fleet.size(); ++i) {
    nlohmann::json s;
    testing::eventually(30s, [&] {
      s = fleet.session(i, 40);
      return !s.is_null() && s["experiences"].get<std::uint64_t>() >= 12u * 199u;
    });
    ASSERT_FALSE(s.is_null()) << "server " << i << " never heard of the session";
    EXPECT_EQ(s["experiences"].get<std::uint64_t>(), 12u * 199u) << "server " << i;
  }
}

// 1b. The same with the client's defaults, the modern learner (minibatch
// updates in single precision, a twin network kept on each server): through
// three budgeted servers the scores are the in-process ones bit for bit.
TEST_P(Transports, TheModernLearnerLearnsThroughServersAsInProcess) {
  Fleet fleet(GetParam(), 3, {.budgeted = true, .publish_ms = 20});
  sim::BoatProtocol protocol;
  protocol.targets = 12;
  const auto run = [&](const sim::Agent& agent) {
    LearnerParameters parameters = client_parameters();
    parameters.seed = 1;
    // Values beside the actions: the carriers' equality at a sixth of the
    // conditioned network's cost (three servers under ThreadSanitizer); the
    // conditioned one crosses a server in ClientServer.EveryTaskRunsThroughTheServerWithTheInProcessScores.
    parameters.modern.conditioned = false;
    sim::LearnerController learner(7, 2, parameters, nullptr, agent, {}, {});
    const double score = sim::run_boat_protocol(learner, protocol, 1).score;
    EXPECT_GT(learner.client().stats().replays, 0u);
    return score;
  };
  sim::Agent remote;
  remote.servers = fleet.servers();
  remote.session = 41;
  remote.key = testing::robot_key(41);
  remote.unpinned = true;  // this server does not sign
  const double through_servers = run(remote);
  const double in_process = run(sim::Agent{});
  EXPECT_EQ(through_servers, in_process);
  const nlohmann::json s = fleet.session(0, 41);
  ASSERT_FALSE(s.is_null());
  EXPECT_EQ(s["parameters"]["algorithm"], "modern");  // the parameter record, under its names
  EXPECT_GT(s["updates"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(s["updates_skipped"], 0);
}

// 2. Kill the followed server: the client follows another within its server
// timeout (800 ms by default) and learning continues; the experiences go on
// to the survivors.
TEST_P(Transports, KillingTheFollowedServerFailsOverAndLearningContinues) {
  Fleet fleet(GetParam(), 3, {});
  Client client(boat_sized(fleet, 31));
  testing::ActLoop loop(client, 5ms);
  ASSERT_TRUE(testing::eventually(60s, [&] {
    const ClientStats s = client.stats();
    if (s.servers_heard != 3 || s.snapshots_applied <= 3) return false;
    for (std::size_t i = 0; i < fleet.size(); ++i) {
      const nlohmann::json j = fleet.session(i, 31);
      if (j.is_null() || j["experiences"].get<std::uint64_t>() < 50) return false;
    }
    return true;
  })) << "every server gets the experiences and the client hears all three";
  EXPECT_EQ(client.stats().servers_known, 3u);
  EXPECT_EQ(client.stats().server_switches, 0u);
  const std::uint32_t followed = client.stats().followed_server_id;
  const std::size_t dying = fleet.index_of(followed);
  ASSERT_LT(dying, fleet.size()) << "the followed server " << followed << " is none of the fleet";
  fleet.kill(dying);
  const auto killed_at = Clock::now();
  ASSERT_TRUE(testing::eventually(30s, [&] {
    const ClientStats s = client.stats();
    return s.followed_server_id != followed && s.followed_server_id != 0 && s.server_alive;
  })) << "the client follows another server";
  const double failover_ms = std::chrono::duration<double, std::milli>(Clock::now() - killed_at).count();
  std::printf("%s: followed another server %.0f ms after the kill\n", name_of(GetParam()).c_str(), failover_ms);
  EXPECT_EQ(client.stats().server_switches, 1u);
  EXPECT_LT(fleet.index_of(client.stats().followed_server_id), fleet.size());
  const std::uint64_t applied = client.stats().snapshots_applied;
  const std::size_t survivor = fleet.index_of(client.stats().followed_server_id);
  const std::uint64_t experiences = fleet.session(survivor, 31)["experiences"];
  EXPECT_TRUE(testing::eventually(30s, [&] {
    return client.stats().snapshots_applied > applied + 5 &&
           fleet.session(survivor, 31)["experiences"].get<std::uint64_t>() > experiences + 50;
  })) << "learning continues on the survivor";
  loop.stop();
  EXPECT_EQ(loop.errors() + loop.learn_errors(), 0u);
}

// 3. A client that joins late gets the server's newest weights when it is
// admitted, not at the next change: the server thinks at most a replay every
// 1,000 s, so its weights change once (its first publish, within the 10 s
// publish interval) and never again; the only snapshot a second client can
// get is the one sent at admission (a publish between fails the test), and
// it is the one the first client acts on.
TEST_P(Transports, AClientThatJoinsLateGetsTheLatestSnapshotWhenAdmitted) {
  // No publish interval runs out during the test (an hour) and thinking never meets a budget: the
  // server publishes only when told to, and the late client can get the snapshot only at admission.
  Fleet fleet(GetParam(), 1, {.budgeted = false, .publish_ms = 3'600'000, .think_rate = 0.001});
  ClientOptions o = boat_sized(fleet, 52);
  Client first(o);
  {
    testing::ActLoop loop(first, 5ms);
    ASSERT_TRUE(testing::eventually(60s, [&] {
      fleet.publish_now(0);  // published once the session has replayed something
      return first.stats().snapshots_applied >= 1;
    }));
  }
  const nlohmann::json before = fleet.session(0, 52);
  const auto joined_at = Clock::now();
  Client late(o);
  ASSERT_TRUE(testing::eventually(30s, [&] { return late.stats().snapshots_applied >= 1; }))
      << "the late client got no snapshot";
  const double join_ms = std::chrono::duration<double, std::milli>(Clock::now() - joined_at).count();
  std::printf("%s: a late client applied the newest snapshot %.1f ms after it was made\n",
              name_of(GetParam()).c_str(), join_ms);
  const nlohmann::json after = fleet.session(0, 52);
  EXPECT_EQ(after["snapshots"], before["snapshots"]) << "a publish came between: the test shows nothing";
  EXPECT_EQ(late.stats().snapshot_id, after["snapshot_id"].get<std::uint64_t>());
  EXPECT_EQ(late.stats().snapshot_id, first.stats().snapshot_id);
}

// 4. Four clients of one session, two servers: each server hears all four
// (its /status lists them), each client hears both and learns.
TEST_P(Transports, FourClientsWithTwoServers) {
  Fleet fleet(GetParam(), 2, {});
  std::vector<std::unique_ptr<Client>> clients;
  std::vector<std::unique_ptr<testing::ActLoop>> loops;
  for (int i = 0; i < 4; ++i) {
    clients.push_back(std::make_unique<Client>(boat_sized(fleet, 61)));
    loops.push_back(std::make_unique<testing::ActLoop>(*clients.back(), 10ms));
  }
  EXPECT_TRUE(testing::eventually(60s, [&] {
    for (const auto& c : clients) {
      const ClientStats s = c->stats();
      if (s.servers_heard != 2 || s.snapshots_applied < 3) return false;
    }
    for (std::size_t i = 0; i < fleet.size(); ++i) {
      const nlohmann::json s = fleet.session(i, 61);
      if (s.is_null() || s["clients_heard"].size() != 4) return false;
    }
    return true;
  })) << "every client hears both servers and learns, every server lists four clients";
  const nlohmann::json heard = fleet.session(0, 61)["clients_heard"];
  for (const auto& c : heard) {
    EXPECT_EQ(c["via"].get<std::string>().substr(0, 3), name_of(GetParam()));
    EXPECT_LT(c["heard_seconds_ago"].get<double>(), 10.0);
  }
  for (auto& l : loops) l->stop();
  for (const auto& l : loops) EXPECT_EQ(l->errors() + l->learn_errors(), 0u);
}

// 5. Following the best (ClientOptions::follow_best): of two servers of one
// session, one thinks freely and one a replay a second, on rewards that
// thinking fits; each reports its quality figure (the RMS advantage-learning
// error of the newest experiences, each scored before training on it,
// PROTOCOL.md §4) in /status and in its heartbeats, and the client ends up
// following the one whose figure is lower, whichever answered first.
TEST_P(Transports, AClientThatFollowsTheBestFollowsTheServerWithTheLowerError) {
  Fleet fleet(GetParam(), std::vector<ServerSetup>{{.think_rate = 0}, {.think_rate = 1}});
  ClientOptions o = boat_sized(fleet, 71);
  o.follow_best = true;
  Client client(o);
  testing::ActLoop loop(client, 5ms, testing::ActLoop::Rewards::learnable);
  std::size_t best = fleet.size();
  ASSERT_TRUE(testing::eventually(60s, [&] {
    const nlohmann::json a = fleet.session(0, 71), b = fleet.session(1, 71);
    if (a.is_null() || b.is_null() || !a["quality"].is_number() || !b["quality"].is_number()) return false;
    const double qa = a["quality"], qb = b["quality"];
    if (!(qa < 0.9 * qb)) return false;  // the free thinker must be clearly better first
    best = 0;
    // Followed, and its figure heard (a client may follow it first because it answered first).
    const ClientStats s = client.stats();
    return s.followed_server_id == fleet.status(0)["server_id"].get<std::uint32_t>() && std::isfinite(s.followed_quality);
  })) << "the client does not follow the server with the lower error";
  EXPECT_EQ(best, 0u);
  const ClientStats s = client.stats();
  EXPECT_TRUE(std::isfinite(s.followed_quality));
  EXPECT_EQ(s.servers_heard, 2u);
  EXPECT_EQ(s.server_switches, 0u) << "nobody went silent";
  loop.stop();
  EXPECT_EQ(loop.errors() + loop.learn_errors(), 0u);
}

// 6. Population-based training: a server thinking one replay a second, told
// of the others, finds that its quality figure lags the free thinker's (on
// rewards that thinking fits; on noise no figure lags by 20%), takes
// its weights and goes on at a perturbed learning rate (x0.8 or x1.25 per
// adoption); it never takes its own weights (it finds itself on a bus and
// ignores its own client).
TEST_P(Transports, PopulationBasedTrainingTakesTheWeightsOfTheBetterServer) {
  Fleet fleet(GetParam(), std::vector<ServerSetup>{{}, {.think_rate = 1, .pbt = true}});
  Client client(boat_sized(fleet, 81));
  testing::ActLoop loop(client, 5ms, testing::ActLoop::Rewards::learnable);
  ASSERT_TRUE(testing::eventually(60s, [&] {
    const nlohmann::json lagging = fleet.session(1, 81);
    return !lagging.is_null() && lagging["pbt_adopted"].get<std::uint64_t>() >= 1;
  })) << "the lagging server never took the better one's weights: " << fleet.status(1)["pbt"];
  const nlohmann::json status = fleet.status(1);
  EXPECT_GE(status["pbt"]["adopted"].get<std::uint64_t>(), 1u);
  const double alpha = fleet.session(1, 81)["alpha"];
  const auto adopted = fleet.session(1, 81)["pbt_adopted"].get<int>();
  const double base = fleet.session(0, 81)["alpha"];  // the session's, as its HELLO gave it
  bool reachable = false;  // base x 0.8^i x 1.25^j, i + j adoptions (one more may land meanwhile)
  for (int i = 0; i <= adopted + 2; ++i) {
    for (int j = 0; i + j <= adopted + 2; ++j) {
      reachable = reachable || std::abs(alpha - base * std::pow(0.8, i) * std::pow(1.25, j)) < 1e-12;
    }
  }
  EXPECT_TRUE(reachable) << alpha;
  EXPECT_EQ(fleet.session(0, 81)["pbt_adopted"], 0) << "the better server does not train by population";
  EXPECT_TRUE(fleet.status(0)["pbt"].is_null());
  loop.stop();
}

// ThreadSanitizer runs the suite over the bus only: the sockets' side is the
// same code, and Cyclone DDS is not instrumented.
#if defined(__SANITIZE_THREAD__)
INSTANTIATE_TEST_SUITE_P(Carriers, Transports, ::testing::Values(Carrier::mem),
                         [](const ::testing::TestParamInfo<Carrier>& p) { return name_of(p.param); });
#else
INSTANTIATE_TEST_SUITE_P(Carriers, Transports, ::testing::Values(Carrier::mem, Carrier::udp, Carrier::dds),
                         [](const ::testing::TestParamInfo<Carrier>& p) { return name_of(p.param); });
#endif

}  // namespace
}  // namespace wirefit
