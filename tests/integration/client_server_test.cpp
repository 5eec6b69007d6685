// Multi-process tests of act-learn-think-C/S: learning through real wirefit-server and
// wirefit-sim processes as in process, thinking budgets, persistence across stops and kills,
// fleets and failover. Helpers: client_server.hpp.
#include "client_server.hpp"

namespace wirefit {
namespace {

using namespace client_server;

// 1. The boat learns through the server as it does in process: with a
// budgeted server (the thesis's fixed thinks per action) both run the same
// think engine on the same experiences in the same order, so the scores are
// bit for bit the same, however the machine schedules the processes.
TEST(ClientServer, BoatLearnsThroughTheServerAsInProcess) {
  ServerProcess server({"--budgeted", "--think-threads", "1"});
  const std::vector<std::string> protocol{"boat", "--runs", "2", "--targets", "20", "--seed", "1"};
  auto local_args = protocol;
  auto remote_args = protocol;
  remote_args.insert(remote_args.end(), {"--agent", server.url(), "--session", "40"});
  const auto local = run_sim(local_args);
  const auto remote = run_sim(remote_args);
  EXPECT_EQ(remote["scores"], local["scores"]);
  EXPECT_EQ(status_of(server)["think_priority"], "normal");  // a dedicated server's default
  EXPECT_EQ(status_of(server)["quality_figure"], "fresh");
  const double r = remote["median"];
  EXPECT_LT(r, 0.5 * static_cast<double>(remote["random"]));
  for (const auto& run : remote["run_details"]) {
    EXPECT_TRUE(run["learner"]["remote"].get<bool>());
    EXPECT_GT(run["learner"]["snapshots_applied"].get<int>(), 1000);
    EXPECT_EQ(run["learner"]["weight_wait_timeouts"], 0);
  }
}

// The safe default end to end (PROTOCOL.md §8): a signing server, a robot that pins its public key
// (wirefit-sim --server-key, a FILE.pub as wirefit-keygen writes it). Every snapshot it applies was
// signed for it over the pairwise keys, and the run is the in-process computation, bit for bit.
TEST(ClientServer, APinnedRobotLearnsThroughASigningServerAsInProcess) {
  const proto::Key seed = proto::random_key();
  const std::string seed_file = signing_seed_file("pinned-sim", seed);
  ASSERT_FALSE(seed_file.empty());
  const std::string pub = seed_file + ".pub";
  std::filesystem::remove(pub);
  ASSERT_EQ(proto::write_public_key_file(pub, proto::signing_key_from_seed(seed).public_key), "");
  ServerProcess server({"--budgeted", "--think-threads", "1", "--signing-key", seed_file});
  std::filesystem::remove(seed_file);
  const std::vector<std::string> protocol{"boat", "--runs", "1", "--targets", "10", "--seed", "5"};
  auto remote_args = protocol;
  remote_args.insert(remote_args.end(), {"--agent", server.url(), "--session", "42", "--server-key", pub});
  const auto local = run_sim(protocol);
  const auto remote = run_sim(remote_args);
  std::filesystem::remove(pub);
  EXPECT_EQ(remote["scores"], local["scores"]);
  const auto& learner = remote["run_details"][0]["learner"];
  EXPECT_TRUE(learner["pinned"].get<bool>());
  EXPECT_GT(learner["snapshots_applied"].get<int>(), 100);
  EXPECT_EQ(learner["snapshots_bad_signature"], 0);
  EXPECT_EQ(learner["hellos_bad_signature"], 0);
  EXPECT_EQ(status_of(server)["snapshots_signed"], true);
}

// `wirefit-sim TASK --agent udp://…` works for every task, and a budgeted
// server makes it the same computation as in process.
// The same over Cyclone DDS with no address configured (PROTOCOL.md §9):
// wirefit-sim --agent dds://0/P finds wirefit-server --dds 0/P, and the
// scores are the in-process ones.
TEST(ClientServer, SimAndServerFindEachOtherOverDdsAndLearnAsInProcess) {
#if defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "Cyclone DDS is not instrumented for ThreadSanitizer";
#endif
  const std::string partition = "sim-" + std::to_string(::getpid());
  ServerProcess server({"--budgeted", "--think-threads", "1", "--dds", "0/" + partition});
  const std::vector<std::string> protocol{"boat", "--runs", "1", "--targets", "10", "--seed", "3"};
  auto remote_args = protocol;
  remote_args.insert(remote_args.end(), {"--agent", "dds://0/" + partition, "--session", "41"});
  const auto local = run_sim(protocol);
  const auto remote = run_sim(remote_args);
  EXPECT_EQ(remote["scores"], local["scores"]);
  const auto& learner = remote["run_details"][0]["learner"];
  EXPECT_EQ(learner["servers_known"], 1);
  EXPECT_EQ(learner["followed_server_id"], status_of(server)["server_id"]);
  EXPECT_EQ(status_of(server)["links"], nlohmann::json::array({"udp://127.0.0.1:" + std::to_string(server.udp()),
                                                               "dds://0/" + partition}));
}

TEST(ClientServer, EveryTaskRunsThroughTheServerWithTheInProcessScores) {
  ServerProcess server({"--budgeted", "--think-threads", "1"});
  const std::vector<std::vector<std::string>> tasks{
      {"cartpole", "--attempts", "8", "--step-budget", "1500", "--thinks", "20"},
      {"track1d", "--steps", "1200", "--block", "200", "--thinks", "20"},
      {"boat", "--targets", "3", "--thinks", "20"},
      {"nomad-servo", "--experiences", "300", "--evaluations", "3", "--thinks", "20"},
      {"nomad-wander", "--actions", "300", "--thinks", "20"},
      {"nomad-forage", "--actions", "300", "--thinks", "20"},
      {"hydra", "--train-actions", "300", "--evaluate-seconds", "3", "--thinks", "20"},
      // The modern learner with action-conditioned values, wire ascent, stored-action values and critic targets, two actions.
      {"reacher", "--defaults", "client", "--train-steps", "600", "--conditioned", "--diversity", "1", "--ascent", "1",
       "--stored-values", "1", "--critic-target"}};
  std::uint32_t session = 70;
  for (const auto& task : tasks) {
    auto remote_args = task;
    remote_args.insert(remote_args.end(), {"--agent", server.url(), "--session", std::to_string(session++)});
    const auto local = run_sim(task);
    const auto remote = run_sim(remote_args);
    EXPECT_EQ(remote["scores"], local["scores"]) << task[0];
    EXPECT_EQ(remote["run_details"][0]["learner"]["weight_wait_timeouts"], 0) << task[0];
  }
}

// SIGTERM: the server stops cleanly, having written every experience and its
// final snapshot; a restart restores exactly that.
TEST(ClientServer, GracefulStopWritesEverythingAndARestartRestoresIt) {
  const std::string data = testing::temp_dir("stop");
  auto server = std::make_unique<ServerProcess>(
      std::vector<std::string>{"--data-dir", data, "--think-threads", "1", "--persist-ms", "100000"});
  ClientOptions o = small_client(server->url(), 12);
  {
    Client client(o);
    ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(5)));
    std::vector<double> s{0.1, 0.2, 0.3}, a{0.5};
    for (int i = 0; i < 500; ++i) {
      s[0] = i * 1e-3;
      ASSERT_EQ(client.learn({s, a, s, -0.1}), Status::ok);
      if (i % 50 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ASSERT_TRUE(testing::eventually(5s, [&] {
      const auto st = session_of(status_of(*server), 12);
      return !st.is_null() && st["experiences"] == 500 && st["snapshot_id"].get<std::uint64_t>() > 0;
    }));
  }
  const auto before = session_of(status_of(*server), 12);
  EXPECT_EQ(before["persisted_snapshot_id"], 0);  // no snapshot file yet: --persist-ms is long
  server->child().signal(SIGTERM);
  EXPECT_EQ(server->child().wait(), 0);
  server.reset();
  server = std::make_unique<ServerProcess>(std::vector<std::string>{"--data-dir", data, "--think-threads", "1"});
  const auto after = session_of(status_of(*server), 12);
  ASSERT_FALSE(after.is_null());
  EXPECT_EQ(after["restored_experiences"], 500);
  EXPECT_EQ(after["experiences"], 500);
  EXPECT_EQ(after["torn_bytes"], 0);
  EXPECT_GE(after["restored_snapshot_id"].get<std::uint64_t>(), before["snapshot_id"].get<std::uint64_t>());
  std::filesystem::remove_all(data);
}

// /status and /metrics are written from one table of counters: every counter
// of a session's /status object is a /metrics sample of the same value, by
// the names the documentation gives (a server at rest, so nothing moves
// between the two readings). A counter added to /status alone fails here.
TEST(ClientServer, StatusAndMetricsShowEverySessionCounterAlike) {
  const std::string data = testing::temp_dir("table");
  server::ServerOptions o;
  o.listen = "";
  o.http = "";
  o.bus = "table-" + std::to_string(::getpid());
  o.key = testing::test_key();
  o.think_threads = 1;
  o.data_dir = data;
  server::Server think(o);
  think.start();
  {
    Client client(small_client("mem://" + o.bus, 31));
    ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(10)));
    std::vector<double> s{0.1, 0.2, 0.3}, a{0.5};
    for (int i = 0; i < 300; ++i) {
      s[0] = i * 1e-3;
      ASSERT_EQ(client.learn({s, a, s, -0.1}), Status::ok);
      if (i % 50 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ASSERT_TRUE(testing::eventually(10s, [&] { return client.stats().snapshots_applied >= 1; }));
    ASSERT_TRUE(testing::eventually(10s, [&] {
      const auto st = session_of(nlohmann::json::parse(think.status()), 31);
      return !st.is_null() && st["experiences"] == 300 && st["persisted"] == 300 && st["quality"].is_number();
    }));
  }
  think.stop();  // at rest: nothing thinks, commits or publishes
  const auto session = session_of(nlohmann::json::parse(think.status()), 31);
  ASSERT_FALSE(session.is_null());
  const std::string metrics = think.metrics();
  const std::map<std::string, std::string> names{
      {"experiences", "wirefit_session_experiences_total"},
      {"stored", "wirefit_session_stored_total"},
      {"replay_overwritten", "wirefit_session_replay_overwritten_total"},
      {"replays", "wirefit_session_replays_total"},
      {"snapshot_id", "wirefit_session_snapshot_id"},
      {"snapshots", "wirefit_session_snapshots_total"},
      {"snapshots_deferred", "wirefit_session_snapshots_deferred_total"},
      {"divergence_resets", "wirefit_session_divergence_resets_total"},
      {"quality", "wirefit_session_quality"},
      {"pbt_adopted", "wirefit_session_pbt_adopted_total"},
      {"alpha", "wirefit_session_alpha"},
      {"nonfinite_restores", "wirefit_session_nonfinite_restores_total"},
      {"updates", "wirefit_session_updates_total"},
      {"updates_skipped", "wirefit_session_updates_skipped_total"},
      {"rewards_saturated", "wirefit_session_rewards_saturated_total"},
      {"inputs_outside", "wirefit_session_inputs_outside_total"},
      {"scaling_widened", "wirefit_session_scaling_widened_total"},
      {"divergence_value", "wirefit_session_divergence_value"},
      {"divergence_limit", "wirefit_session_divergence_limit"},
      {"memory_reserved_bytes", "wirefit_session_memory_reserved_bytes"},
      {"replay_bytes", "wirefit_session_replay_bytes"},
      {"recent_reward", "wirefit_session_recent_reward"},
      {"queue_dropped", "wirefit_session_queue_dropped_total"},
      {"persisted", "wirefit_session_persisted_experiences"},
      {"restored_experiences", "wirefit_session_restored_experiences"},
      {"restored_snapshot_id", "wirefit_session_restored_snapshot_id"},
      {"persisted_snapshot_id", "wirefit_session_persisted_snapshot_id"},
      {"torn_bytes", "wirefit_session_torn_bytes"},
      {"duplicates", "wirefit_session_duplicates_total"},
      {"missing", "wirefit_session_missing_total"},
      {"forgotten", "wirefit_session_forgotten_total"},
      {"damaged_records", "wirefit_session_damaged_records_total"},
      {"snapshot_errors", "wirefit_session_snapshot_errors_total"},
      {"log_errors", "wirefit_session_log_errors_total"},
      {"log_refused", "wirefit_session_log_refused_total"},
      {"can_persist", "wirefit_session_can_persist"},
      {"clients", "wirefit_session_clients"},
      {"datagrams", "wirefit_session_datagrams_total"},
      {"datagrams_lost", "wirefit_session_datagrams_lost_total"},
      {"datagrams_reordered", "wirefit_session_datagrams_reordered_total"},
  };
  // What the session is rather than what it counts: its shape and parameters.
  const std::set<std::string> identity{"session", "state_size", "action_size", "hidden", "wires", "parameter_digest"};
  for (const auto& [key, value] : session.items()) {
    if (!value.is_number() || identity.count(key) > 0) continue;
    const auto name = names.find(key);
    ASSERT_NE(name, names.end()) << key << " is in /status but not in this test's list of /metrics names";
    const double sample = testing::metric(metrics, name->second + "{session=\"31\"}");
    EXPECT_DOUBLE_EQ(sample, value.get<double>()) << key << " / " << name->second;
  }
  for (const auto& [key, name] : names) EXPECT_TRUE(session.contains(key)) << key;
  // The figures are of this run, not zeros everywhere.
  EXPECT_EQ(session["experiences"], 300);
  EXPECT_GT(session["replays"].get<double>(), 0);
  EXPECT_GT(session["snapshot_id"].get<double>(), 0);
  EXPECT_TRUE(session["quality"].is_number());
  EXPECT_EQ(session["can_persist"], 1);
  EXPECT_GT(session["datagrams"].get<double>(), 0);
  std::filesystem::remove_all(data);
}

// PROTOCOL.md §4: a server may cap the replay capacity. Its answer then
// differs from the client's HELLO in that field alone, and the client still
// follows it; after a restart the session (written with the capped
// capacity) still takes that client's HELLO.
TEST(ClientServer, AServerThatCapsTheReplayCapacityIsFollowedAndRestoredWithIt) {
  const std::string data = testing::temp_dir("capped");
  auto server = std::make_unique<ServerProcess>(
      std::vector<std::string>{"--data-dir", data, "--think-threads", "1", "--max-replay", "5000"});
  ClientOptions o = small_client(server->url(), 51);
  o.parameters.replay_capacity = 100'000;
  Client client(o);
  ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(30)));
  const std::vector<double> s{0.1, 0.2, 0.3}, a{0.5};
  for (int i = 0; i < 100; ++i) ASSERT_EQ(client.learn({s, a, s, -0.1}), Status::ok);
  ASSERT_TRUE(testing::eventually(30s, [&] { return client.stats().durable_acknowledged == 100; }));
  EXPECT_EQ(client.stats().received_rejected[static_cast<std::size_t>(proto::DecodeError::wrong_shape)], 0u);
  server->child().signal(SIGKILL);
  server->child().wait();
  server = std::make_unique<ServerProcess>(
      std::vector<std::string>{"--data-dir", data, "--think-threads", "1", "--max-replay", "5000"});
  // The client finds its server again on another port only if told; here it keeps learning
  // against the restarted server through a fresh client with the same HELLO.
  ClientOptions again = o;
  again.servers = {server->url()};
  again.key = wirefit::testing::robot_key(51);
  again.unpinned = true;  // this server does not sign
  Client second(again);
  ASSERT_TRUE(second.wait_for_server(std::chrono::seconds(30)));
  for (int i = 0; i < 50; ++i) ASSERT_EQ(second.learn({s, a, s, -0.1}), Status::ok);
  // Received and stored (the think engine stores what the listener received, a moment later).
  ASSERT_TRUE(testing::eventually(30s, [&] {
    const auto st = session_of(status_of(*server), 51);
    return !st.is_null() && st["experiences"] == 150 && st["stored"] == 150;
  }));
  const auto status = status_of(*server);
  EXPECT_EQ(status["datagrams_rejected"]["wrong_shape"], 0);
  EXPECT_EQ(session_of(status, 51)["stored"], 150);
  std::filesystem::remove_all(data);
}

// A real-time thinking cap (--think-cap): a robot that never waits gets at
// most the cap's replays per stored experience, however idle the server is.
TEST(ClientServer, TheThinkCapBoundsReplaysPerExperience) {
  ServerProcess server({"--think-threads", "1", "--think-cap", "7"});
  ClientOptions o = small_client(server.url(), 61);
  Client client(o);
  ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(30)));
  learn_varied(client, 300);
  ASSERT_TRUE(testing::eventually(30s, [&] {
    const auto st = session_of(status_of(server), 61);
    return !st.is_null() && st["stored"] == 300 && st["replays"] == 7 * 300;
  }));
  std::this_thread::sleep_for(200ms);  // an idle server with nothing owed thinks no further
  EXPECT_EQ(session_of(status_of(server), 61)["replays"], 7 * 300);
  EXPECT_EQ(status_of(server)["think_cap"], 7);
}

// --think-rate: a session never replays faster than the rate, however idle
// the server (a bound that load only makes easier to keep).
TEST(ClientServer, TheThinkRateBoundsReplaysPerSecond) {
  const auto start = std::chrono::steady_clock::now();
  ServerProcess server({"--think-threads", "1", "--think-cap", "none", "--think-rate", "1000"});
  ClientOptions o = small_client(server.url(), 63);
  Client client(o);
  ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(30)));
  learn_varied(client, 50);
  ASSERT_TRUE(testing::eventually(30s, [&] {
    const auto st = session_of(status_of(server), 63);
    return !st.is_null() && st["stored"] == 50 && st["replays"].get<double>() > 0;
  }));
  std::this_thread::sleep_for(300ms);
  const double thinks = session_of(status_of(server), 63)["replays"].get<double>();
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LE(thinks, 1000.0 * elapsed + 20);
  EXPECT_EQ(status_of(server)["think_rate"], 1000.0);
  EXPECT_EQ(status_of(server)["think_cap"], "none");
}

// --snapshot-rate-mb: a session whose network is large publishes its snapshots at most at the
// rate (bytes published never exceed the rate times the server's uptime, plus one snapshot and
// the bucket's tenth of a second), the rest of its publishes put off and counted; and a budgeted
// lockstep client, which waits for each snapshot, is delayed, never left waiting: every wait ends.
TEST(ClientServer, TheSnapshotRateBoundsASessionsSnapshotBytesAndDefersNeverDrops) {
  const double rate = 1.0 * (1 << 20);
  ServerProcess server({"--think-threads", "1", "--budgeted", "--publish-ms", "5", "--snapshot-rate-mb", "1"});
  ClientOptions o = small_client(server.url(), 64);
  o.parameters.hidden = 128;
  o.parameters.modern.hidden2 = 128;
  Snapshot shape = Learner(o.state_size, o.action_size, o.parameters).snapshot();
  shape.twin_weights.clear();  // as a server sends it
  const double bytes = static_cast<double>(encode_snapshot(shape).size());
  ASSERT_GT(bytes, 0.1 * rate) << "a snapshot small against the rate proves nothing";
  Client client(o);
  ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(30)));
  std::vector<double> s{0.1, 0.2, 0.3}, a{0.5};
  for (int i = 0; i < 12; ++i) {
    s[0] = 0.01 * i;
    ASSERT_EQ(client.learn({s, a, s, -0.1}), Status::ok);
    ASSERT_TRUE(client.wait_for_weights(std::chrono::seconds(60))) << "step " << i;
  }
  const nlohmann::json status = status_of(server);
  const nlohmann::json session = session_of(status, 64);
  const double published = session["snapshots"].get<double>();
  EXPECT_GE(published, 12.0);
  EXPECT_LE(published * bytes, rate * status["uptime_seconds"].get<double>() + bytes + 0.1 * rate)
      << published << " snapshots of " << bytes << " bytes";
  EXPECT_GT(session["snapshots_deferred"].get<std::uint64_t>(), 0u);
  std::printf("%.0f snapshots of %.0f bytes in %.2f s, %llu publishes deferred\n", published, bytes,
              status["uptime_seconds"].get<double>(),
              static_cast<unsigned long long>(session["snapshots_deferred"].get<std::uint64_t>()));
}

// By default the real-time cap is the session's own `thinks`: real time
// thinks per experience what lockstep does, and no more.
TEST(ClientServer, TheDefaultThinkCapIsTheSessionsThinks) {
  ServerProcess server({"--think-threads", "1"});
  ClientOptions o = small_client(server.url(), 62);
  o.parameters.thinks = 11;
  Client client(o);
  ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(30)));
  learn_varied(client, 200);
  ASSERT_TRUE(testing::eventually(30s, [&] {
    const auto st = session_of(status_of(server), 62);
    return !st.is_null() && st["stored"] == 200 && st["replays"] == 11 * 200;
  }));
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(session_of(status_of(server), 62)["replays"], 11 * 200);
  EXPECT_EQ(status_of(server)["think_cap"], "thinks");
}

// A robot whose reward is not scaled (the transform off, targets unbounded)
// sends a reward of 1e308: the server undoes the overflowing training and
// counts it, every snapshot it publishes or saves has finite weights (the
// decoder refuses any other), and the session keeps learning.
// The thesis's learner: a reward of 1e308 overflows its training, and the
// weights are put back (nonfinite_restores). The modern learner skips a
// non-finite gradient instead (BatchTrainer.NeverStepsOnANonFiniteGradient).
// The server here takes any finite value (--max-magnitude 0; by default it
// refuses 1e308 at ingest, ClientServerRobustness.NothingIsTakenFrom...), so
// that the defence behind that bound is what is tested.
TEST(ClientServer, AnOverflowingRewardNeverReachesAPublishedOrSavedSnapshot) {
  const std::string data = testing::temp_dir("overflow");
  ServerProcess server(
      {"--data-dir", data, "--budgeted", "--think-threads", "1", "--persist-ms", "50", "--max-magnitude", "0"});
  ClientOptions o;
  o.parameters = thesis_client_parameters();
  o.state_size = 2;
  o.action_size = 1;
  o.servers = {server.url()};
  o.key = wirefit::testing::robot_key(31);
  o.unpinned = true;  // this server does not sign
  o.session = 31;
  o.parameters.reward_transform = false;
  o.parameters.wire_bound = 0.0;
  o.parameters.scaling.mode = ScalingMode::none;  // the raw reward overflows
  o.parameters.thinks = 20;
  Client client(o);
  ASSERT_TRUE(client.wait_for_server(std::chrono::seconds(30)));
  std::vector<double> s{0.1, -0.2}, n{0.2, -0.1}, a{0.3};
  for (int i = 0; i < 300; ++i) {
    s[0] = std::sin(0.1 * i);
    n[0] = std::sin(0.1 * i + 0.1);
    const double reward = i == 100 ? 1e308 : -0.1 * std::abs(s[0]);
    ASSERT_EQ(client.learn({s, a, n, reward}), Status::ok);
    if (i % 50 == 49) client.wait_for_weights(std::chrono::seconds(5));  // pacing only
  }
  ASSERT_TRUE(testing::eventually(30s, [&] {
    const auto st = session_of(status_of(server), 31);
    return !st.is_null() && st["experiences"] == 300 && st["persisted_snapshot_id"].get<std::uint64_t>() > 0 &&
           st["persisted_snapshot_id"] == st["snapshot_id"];
  }));
  const auto st = session_of(status_of(server), 31);
  EXPECT_GE(st["nonfinite_restores"].get<std::uint64_t>(), 1u);
  EXPECT_EQ(st["stored"], 300);
  // The client acts on the session's newest weights: they decoded (finite).
  EXPECT_TRUE(testing::eventually(30s, [&] {
    return client.stats().snapshot_id == session_of(status_of(server), 31)["snapshot_id"].get<std::uint64_t>();
  }));
  EXPECT_EQ(client.stats().snapshots_refused, 0u);
  Snapshot saved;
  ASSERT_EQ(load_snapshot(data + "/session-31/snapshot.bin", saved), SnapshotError::ok);
  for (const double w : saved.weights) ASSERT_TRUE(std::isfinite(w));
  std::filesystem::remove_all(data);
}

// 2. Eight robots feed one session while four other sessions learn at once.
// A fleet's interleaving depends on timing, so its learning does too; its
// shared learner must learn all the same, with no second try: every member
// within 0.5 of its targets over targets 16-20. The one exception is the
// thesis's coping strategy (§7.6.2): a session that diverged was reset to
// random weights, and a reset late in the run costs the members their last
// targets, so then every member must still score under half its random
// score, as a single session must. docs/RESULTS.md ("A fleet") measures how
// often that happens, loaded and not.
TEST(ClientServer, FleetInOneSessionAndSeveralSessionsAllLearn) {
  ServerProcess server({"--budgeted", "--think-threads", "1"});
  auto start = [&](std::vector<std::unique_ptr<Child>>& sims, int seed, int session) {
    sims.push_back(std::make_unique<Child>(std::vector<std::string>{
        WIREFIT_SIM_BIN, "boat", "--targets", "20", "--seed", std::to_string(seed),
        "--agent", server.url(), "--session", std::to_string(session), "--key", testing::robot_key_file(session),
        "--unpinned",
        "--json"}));
  };
  // A fleet of 8 in session 500 and 4 single sessions beside it. The first
  // robot creates the session (its seed seeds the shared learner); seven join it.
  const std::uint32_t session = 500;
  std::vector<std::unique_ptr<Child>> sims;
  start(sims, 100, static_cast<int>(session));
  ASSERT_TRUE(testing::eventually(5s, [&] { return !session_of(status_of(server), session).is_null(); }));
  for (int i = 1; i < 8; ++i) start(sims, 100 + i, static_cast<int>(session));
  for (int i = 0; i < 4; ++i) start(sims, 200 + i, 601 + i);
  std::vector<double> scores(sims.size()), randoms(sims.size());
  for (std::size_t i = 0; i < sims.size(); ++i) {
    auto [code, out] = sims[i]->finish(240s);
    EXPECT_EQ(code, 0);
    if (code != 0) continue;
    const auto summary = last_json_line(out);
    // The score is the mean distance over targets 16-20 (the last five).
    scores[i] = summary["median"];
    randoms[i] = summary["random"];
    std::printf("session %u client %zu: score %.3f (random %.3f)\n",
                i < 8 ? session : 601 + static_cast<unsigned>(i - 8), i, scores[i], randoms[i]);
  }
  const auto one = session_of(status_of(server), session);
  const std::uint64_t resets = one["divergence_resets"];
  std::printf("session %u: %llu divergence resets\n", session, static_cast<unsigned long long>(resets));
  // Every robot learned: under half its random score, the line of a single
  // session (docs/RESULTS.md, "A fleet"). The fleet as a whole learned from
  // eight robots' experience: its median member is at the 0.5 a single boat
  // reaches only after twice the targets, unless its learner diverged and was
  // reset (§7.6.2), which costs every member its last targets. One member's
  // mean over five targets can be far above its fleet's (CI: 1.07 beside
  // seven at 0.25-0.30, no reset), so 0.5 is the fleet's line, not each member's.
  for (std::size_t i = 0; i < sims.size(); ++i) {
    if (i < 8) {
      EXPECT_LT(scores[i], 0.5 * randoms[i]) << "fleet member " << i << " did not learn (" << resets
                                             << " divergence resets)";
    } else {
      EXPECT_LT(scores[i], 0.5 * randoms[i]) << "single session " << 601 + i - 8 << " did not learn";
    }
  }
  const double fleet_median = median(std::vector<double>(scores.begin(), scores.begin() + 8));
  std::printf("session %u: median member %.3f\n", session, fleet_median);
  if (resets == 0) {
    EXPECT_LE(fleet_median, 0.5) << "the fleet did not learn from its shared experience";
  }
  EXPECT_EQ(one["clients"], 8);
  // Every step but the first of each target; a datagram lost on loopback is counted, not hidden.
  const std::uint64_t expected = 8 * 20 * 199;
  EXPECT_GE(one["experiences"].get<std::uint64_t>() + 10 * one["datagrams_lost"].get<std::uint64_t>(), expected);
  EXPECT_LE(one["experiences"].get<std::uint64_t>(), expected);
  const auto status = status_of(server);
  for (int s = 601; s <= 604; ++s) {
    const auto single = session_of(status, static_cast<std::uint32_t>(s));
    ASSERT_FALSE(single.is_null()) << s;
    EXPECT_EQ(single["clients"], 1);
    EXPECT_LE(single["experiences"].get<std::uint64_t>(), 20u * 199);
    EXPECT_GE(single["experiences"].get<std::uint64_t>() + 10 * single["datagrams_lost"].get<std::uint64_t>(),
              20u * 199);
    EXPECT_GE(single["replays"].get<std::uint64_t>(), 200u * 20 * 199);
  }
}

// 3. SIGKILL the server mid-run: the loop keeps its period and keeps acting;
// a restart on the same data directory restores the experiences and the
// snapshot, and learning continues.
TEST(ClientServer, ServerKilledMidRunRestoresAndLearningContinues) {
  const std::string data = testing::temp_dir("kill");
  auto server = std::make_unique<ServerProcess>(
      std::vector<std::string>{"--data-dir", data, "--think-threads", "1", "--publish-ms", "20",
                               "--persist-ms", "50"});
  const std::uint16_t port = server->udp();
  Client client(boat_sized(server->url(), 9));
  testing::ActLoop loop(client, 10ms);  // 100 Hz
  ASSERT_TRUE(testing::eventually(5s, [&] {
    const auto s = session_of(status_of(*server), 9);
    return !s.is_null() && s["persisted"].get<std::uint64_t>() >= 100 && client.stats().snapshots_applied > 5;
  }));
  std::this_thread::sleep_for(200ms);  // let a persist pass cover the snapshot too
  const auto before = session_of(status_of(*server), 9);
  const std::uint64_t persisted = before["persisted"];
  const std::uint64_t snapshot_before = before["persisted_snapshot_id"];
  EXPECT_GT(snapshot_before, 0u);
  server->child().signal(SIGKILL);
  EXPECT_EQ(server->child().wait(), -SIGKILL);
  server.reset();

  loop.reset_lateness();
  const std::uint64_t acts_at_kill = loop.acts();
  std::this_thread::sleep_for(1s);
  // The loop kept acting at its period with no server.
  EXPECT_GE(loop.acts() - acts_at_kill, 80u);
  EXPECT_EQ(loop.errors(), 0u);
  EXPECT_LT(loop.worst_lateness_ms(), 50.0);
  const ClientStats dead = client.stats();
  EXPECT_FALSE(dead.server_alive);
  EXPECT_GE(dead.weights_age_seconds, 0.9);  // still acting on the last good weights, and saying how old they are

  server = std::make_unique<ServerProcess>(
      std::vector<std::string>{"--data-dir", data, "--think-threads", "1", "--publish-ms", "20"}, port);
  const auto restored = session_of(status_of(*server), 9);
  ASSERT_FALSE(restored.is_null());
  EXPECT_GE(restored["restored_experiences"].get<std::uint64_t>(), persisted);
  EXPECT_GE(restored["experiences"].get<std::uint64_t>(), persisted);
  EXPECT_GE(restored["restored_snapshot_id"].get<std::uint64_t>(), snapshot_before);
  // Learning continues: more experiences, more thinking, new weights applied.
  const std::uint64_t applied = client.stats().snapshots_applied;
  ASSERT_TRUE(testing::eventually(5s, [&] {
    const auto s = session_of(status_of(*server), 9);
    return s["experiences"].get<std::uint64_t>() > restored["experiences"].get<std::uint64_t>() + 50 &&
           client.stats().snapshots_applied > applied + 5 && client.stats().server_alive;
  }));
  EXPECT_GT(client.stats().snapshot_id, restored["restored_snapshot_id"].get<std::uint64_t>());
  loop.stop();
  EXPECT_EQ(loop.errors(), 0u);
  std::filesystem::remove_all(data);
}

// Two think servers: experiences fan out to both; the client follows one
// server's weights and, when that one dies, fails over to the other.
TEST(ClientServer, ExperiencesFanOutAndTheClientFailsOverToAnotherServer) {
  std::array<std::unique_ptr<ServerProcess>, 2> servers;
  for (auto& s : servers) {
    s = std::make_unique<ServerProcess>(std::vector<std::string>{"--think-threads", "1", "--publish-ms", "20"});
  }
  ClientOptions o = boat_sized(servers[0]->url(), 31);
  o.servers.push_back(servers[1]->url());
  Client client(o);
  testing::ActLoop loop(client, 5ms);
  ASSERT_TRUE(testing::eventually(5s, [&] {
    const auto a = session_of(status_of(*servers[0]), 31), b = session_of(status_of(*servers[1]), 31);
    return !a.is_null() && !b.is_null() && a["experiences"].get<std::uint64_t>() > 50 &&
           b["experiences"].get<std::uint64_t>() > 50 && client.stats().snapshots_applied > 3;
  })) << "both servers get the experiences";
  const int followed = client.stats().followed_server;
  ASSERT_TRUE(followed == 0 || followed == 1);
  EXPECT_EQ(client.stats().server_switches, 0u);
  auto& dying = servers[static_cast<std::size_t>(followed)];
  dying->child().signal(SIGKILL);
  dying->child().wait();
  dying.reset();
  const std::uint64_t applied = client.stats().snapshots_applied;
  ASSERT_TRUE(testing::eventually(5s, [&] {
    const ClientStats s = client.stats();
    return s.followed_server == 1 - followed && s.server_alive && s.snapshots_applied > applied + 5;
  })) << "the client follows the other server's weights";
  EXPECT_EQ(client.stats().server_switches, 1u);
  loop.stop();
  EXPECT_EQ(loop.errors(), 0u);
}

}  // namespace
}  // namespace wirefit
