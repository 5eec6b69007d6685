// Durable think servers (PROTOCOL.md §6), multi-process on 127.0.0.1: a
// wirefit-server killed with SIGKILL at random points while a client streams
// experiences, slowly and fast, and restarted on the same data directory.
// After every kill the log on disk holds every experience the client had been
// told was durable; once the client has resent what the dead server had not
// made durable, the log holds every experience the client numbered, each
// once. Bounded: WIREFIT_KILL_ROUNDS rounds per rate (default 50), each well
// under a second. An unusable data directory stops the server with status 1.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <thread>

#include "harness.hpp"
#include "wirefit/client.hpp"
#include "wirefit/server/experience_log.hpp"

namespace wirefit {
namespace {

using namespace std::chrono_literals;
using testing::ServerProcess;

constexpr std::uint32_t kClient = 0xC0FFEE01;

struct Logged {
  std::set<std::uint64_t> numbers;
  std::uint64_t duplicates = 0;
};

// What the session's log holds of kClient's experiences (opened as the server would open it).
Logged logged(const std::string& data, std::uint32_t session) {
  Logged out;
  server::LogRestore r;
  server::ExperienceLog log(data + "/session-" + std::to_string(session), 3, 1, 1u << 30, r,
                            [&](std::uint64_t, std::uint32_t client, std::uint64_t number, const ExperienceView&) {
                              if (client == kClient && !out.numbers.insert(number).second) ++out.duplicates;
                            });
  return out;
}

int rounds() {
  const char* v = std::getenv("WIREFIT_KILL_ROUNDS");
  return v != nullptr ? std::max(1, std::atoi(v)) : 50;
}

void kill_nine_rounds(int per_second, std::uint32_t session, std::uint64_t seed) {
  const std::string data = testing::temp_dir("durable-" + std::to_string(session));
  const std::vector<std::string> args{"--data-dir", data, "--think-threads", "1", "--commit-ms", "2"};
  auto server = std::make_unique<ServerProcess>(args);
  const std::uint16_t port = server->udp();
  ClientOptions o;
  o.state_size = 3;
  o.action_size = 1;
  o.servers = {server->url()};
  o.key = wirefit::testing::robot_key(session);
  o.unpinned = true;  // this server does not sign
  o.session = session;
  o.client_id = kClient;
  o.parameters.replay_capacity = 400000;  // the log keeps them all (it rotates at the replay capacity)
  o.parameters.divergence.mode = DivergenceMode::off;
  o.resend_capacity = 1 << 17;
  o.queue_capacity = 1 << 15;
  o.server_timeout = 300ms;
  Client client(o);
  ASSERT_TRUE(client.wait_for_server(5s));

  std::atomic<bool> feeding{true};
  std::thread feeder([&] {
    // `per_second` experiences a second, in 1 ms steps.
    std::vector<double> s{0.1, 0.2, 0.3}, a{0.5};
    double owed = 0.0;
    std::uint64_t i = 0;
    // At most 300,000 in all, so that the log never rotates (at the replay capacity, 400,000) and
    // every number stays on disk however long a loaded machine makes the rounds.
    while (feeding.load()) {
      for (owed += per_second / 1000.0; owed >= 1.0 && i < 300000; owed -= 1.0) {
        s[0] = static_cast<double>(i++ % 1000) * 1e-3;
        client.learn({s, a, s, -0.1});
      }
      std::this_thread::sleep_for(1ms);
    }
  });

  std::mt19937_64 rng(seed);
  std::uint64_t checked = 0;
  for (int round = 0; round < rounds(); ++round) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20 + rng() % 130));  // a random point of ingest
    const ClientStats at_kill = client.stats();
    const std::uint64_t acknowledged = at_kill.durable_acknowledged;
    // What the client has already counted as lost (its resend buffer overwrote it before every server
    // had it: only when the server falls far behind, as on a loaded machine) may be missing; nothing else.
    const std::uint64_t declared_lost = at_kill.unacknowledged_overwritten + at_kill.resend_skipped;
    server->child().signal(SIGKILL);
    ASSERT_EQ(server->child().wait(), -SIGKILL);
    server.reset();
    // Everything the client was told is durable is on disk.
    const Logged on_disk = logged(data, session);
    std::uint64_t missing = 0, first_missing = 0, last_missing = 0;
    for (std::uint64_t n = 0; n < acknowledged; ++n) {
      if (on_disk.numbers.count(n) != 0) continue;
      if (missing++ == 0) first_missing = n;
      last_missing = n;
    }
    ASSERT_LE(missing, declared_lost) << "round " << round << ": " << missing << " of " << acknowledged
                           << " acknowledged experiences lost, numbers " << first_missing << " to " << last_missing
                           << "; the log holds " << on_disk.numbers.size() << ", up to "
                           << (on_disk.numbers.empty() ? 0 : *on_disk.numbers.rbegin());
    EXPECT_EQ(on_disk.duplicates, 0u) << "round " << round;
    checked += acknowledged;
    server = std::make_unique<ServerProcess>(args, port);
  }
  feeding.store(false);
  feeder.join();
  // The client catches up: it resends what the killed servers had not made durable.
  const auto caught_up = [&] {
    const ClientStats st = client.stats();
    return st.experiences_sent > 0 && st.durable_acknowledged == st.experiences_sent;
  };
  ASSERT_TRUE(testing::eventually(20s, caught_up)) << client.stats().durable_acknowledged << " of "
                                                   << client.stats().experiences_sent;
  const ClientStats st = client.stats();
  EXPECT_GT(st.experiences_resent, 0u);  // the killed servers had not made everything durable
  server->child().signal(SIGTERM);
  EXPECT_EQ(server->child().wait(), 0);
  server.reset();
  const Logged all = logged(data, session);
  EXPECT_EQ(all.duplicates, 0u);
  // Every experience the client numbered, once; less only what it counted as lost.
  const std::uint64_t declared_lost = st.unacknowledged_overwritten + st.resend_skipped;
  EXPECT_LE(all.numbers.size(), st.experiences_sent);
  EXPECT_GE(all.numbers.size() + declared_lost, st.experiences_sent);
  if (declared_lost == 0) {
    EXPECT_EQ(all.numbers.size(), st.experiences_sent);
  }
  EXPECT_GT(checked, 0u);
  std::printf("[ rate %d/s ] %d kills, %llu experiences numbered, %llu resent, %llu in the log once, %llu counted "
              "as lost by the client\n",
              per_second, rounds(), static_cast<unsigned long long>(st.experiences_sent),
              static_cast<unsigned long long>(st.experiences_resent),
              static_cast<unsigned long long>(all.numbers.size()), static_cast<unsigned long long>(declared_lost));
  std::filesystem::remove_all(data);
}

TEST(Durability, KillNineAtRandomPointsOfSlowIngestLosesNothingAcknowledged) { kill_nine_rounds(500, 101, 1); }

TEST(Durability, KillNineAtRandomPointsOfFastIngestLosesNothingAcknowledged) { kill_nine_rounds(20000, 102, 2); }

nlohmann::json session_status(std::uint16_t http, std::uint32_t session) {
  const std::string body = testing::http_get(http, "/status");
  if (body.empty()) return {};
  const nlohmann::json status = nlohmann::json::parse(body);
  for (const auto& s : status["sessions"]) {
    if (s["session"] == session) return s;
  }
  return {};
}

ClientOptions small_client(const std::string& url, std::uint32_t session) {
  ClientOptions o = testing::keyed_client(url, session, 3, 1);
  o.client_id = kClient;
  o.parameters.divergence.mode = DivergenceMode::off;
  return o;
}

void learn_some(Client& client, int n, int first = 0) {
  std::vector<double> s{0.1, 0.2, 0.3}, a{0.5};
  for (int i = first; i < first + n; ++i) {
    s[0] = i * 1e-3;
    client.learn({s, a, s, -0.1});
    if (i % 50 == 0) std::this_thread::sleep_for(2ms);
  }
}

// The newest snapshot damaged or missing: the one kept before it is used, and the restore says so.
TEST(Durability, ADamagedOrMissingSnapshotFallsBackToThePreviousOne) {
  const std::string data = testing::temp_dir("snapshots");
  const std::string dir = data + "/session-31";
  int learned = 0;
  {
    ServerProcess server({"--data-dir", data, "--think-threads", "1", "--persist-ms", "30"});
    Client client(small_client(server.url(), 31));
    ASSERT_TRUE(client.wait_for_server(5s));
    // Until two snapshots of learned weights are on disk (persisted_snapshot_id past a first
    // non-zero id), so that snapshot.bin.1 holds learned weights too: however slowly the machine
    // runs, in batches of 50 experiences, each made durable before the next.
    std::uint64_t first_persisted = 0;
    bool two_persisted = false;
    for (int batch = 0; batch < 40 && !two_persisted; ++batch) {
      learn_some(client, 50, learned);
      learned += 50;
      ASSERT_TRUE(testing::eventually(10s, [&] { return client.stats().durable_acknowledged == static_cast<std::uint64_t>(learned); }));
      two_persisted = testing::eventually(2s, [&] {
        const auto s = session_status(server.http(), 31);
        const std::uint64_t id = s.is_null() ? 0 : s["persisted_snapshot_id"].get<std::uint64_t>();
        if (first_persisted == 0) first_persisted = id;
        return first_persisted > 0 && id > first_persisted;
      });
    }
    ASSERT_TRUE(two_persisted);
    ASSERT_TRUE(std::filesystem::exists(dir + "/snapshot.bin.1"));
    server.child().signal(SIGTERM);
    ASSERT_EQ(server.child().wait(), 0);
  }
  for (const std::string damage : {"flip", "truncate", "missing"}) {
    std::filesystem::copy_file(dir + "/snapshot.bin.1", data + "/previous", std::filesystem::copy_options::overwrite_existing);
    const std::string newest = dir + "/snapshot.bin";
    if (damage == "flip") {
      std::fstream f(newest, std::ios::in | std::ios::out | std::ios::binary);
      f.seekp(40);
      f.put('\x55');
    } else if (damage == "truncate") {
      std::filesystem::resize_file(newest, 17);
    } else {
      std::filesystem::remove(newest);
    }
    ServerProcess server({"--data-dir", data, "--think-threads", "1", "--persist-ms", "100000"});
    const auto s = session_status(server.http(), 31);
    ASSERT_FALSE(s.is_null()) << damage << ": " << testing::http_get(server.http(), "/status");
    EXPECT_EQ(s["restored_snapshot_file"], "snapshot.bin.1") << damage;
    EXPECT_GT(s["restored_snapshot_id"].get<std::uint64_t>(), 0u) << damage;
    EXPECT_EQ(s["restored_experiences"], learned) << damage;  // the log does not depend on the snapshot
    if (damage != "missing") {
      EXPECT_EQ(s["set_aside"].size(), 1u) << damage;  // kept, not deleted
    }
    server.child().signal(SIGTERM);
    ASSERT_EQ(server.child().wait(), 0);
    // The graceful stop wrote a new snapshot.bin and kept the one it restored from.
    EXPECT_TRUE(std::filesystem::exists(newest)) << damage;
  }
  std::filesystem::remove_all(data);
}

// A file-size limit (RLIMIT_FSIZE, via prlimit) makes the log's writes fail with EFBIG: the server
// keeps running, says in /healthz and /status that it cannot persist, and acknowledges as durable
// only what reached the disk.
TEST(Durability, AFileSizeLimitIsReportedNotFatalAndNothingUnwrittenIsAcknowledged) {
  const std::string data = testing::temp_dir("fsize");
  testing::ServerProcess server({"--data-dir", data, "--think-threads", "1"}, 0, {"/usr/bin/prlimit", "--fsize=24000"});
  testing::Child& child = server.child();
  const std::uint16_t udp = server.udp(), http = server.http();
  EXPECT_EQ(testing::http_get(http, "/healthz"), "ok\n");
  Client client(small_client("udp://127.0.0.1:" + std::to_string(udp), 32));
  ASSERT_TRUE(client.wait_for_server(5s));
  learn_some(client, 2000);  // 2,000 records of 83 bytes: far past 24,000 bytes
  ASSERT_TRUE(testing::eventually(10s, [&] {
    const auto s = session_status(http, 32);
    return !s.is_null() && s["experiences"] == 2000 && s["health"] != "ok";
  }));
  const auto s = session_status(http, 32);
  EXPECT_NE(s["health"].get<std::string>().find("File too large"), std::string::npos) << s["health"];
  EXPECT_GT(s["log_errors"].get<std::uint64_t>(), 0u);
  EXPECT_NE(testing::http_get(http, "/healthz").find("cannot persist"), std::string::npos);
  const std::uint64_t durable = client.stats().durable_acknowledged;
  EXPECT_LT(durable, 2000u);
  EXPECT_LE(durable, s["persisted"].get<std::uint64_t>());
  EXPECT_GT(durable, 0u);
  child.signal(SIGTERM);
  EXPECT_EQ(child.wait(), 0);  // alive to the end: no SIGXFSZ
  // What was acknowledged is on disk.
  const Logged on_disk = logged(data, 32);
  for (std::uint64_t n = 0; n < durable; ++n) ASSERT_TRUE(on_disk.numbers.count(n)) << n;
  std::filesystem::remove_all(data);
}

// A full disk at start (a 4 MiB tmpfs, filled): the server starts all the same, restores what is
// there, serves, and says it cannot persist; it acknowledges nothing new as durable until space
// is freed, and then everything, without a restart. Needs root (it mounts the tmpfs).
TEST(Durability, AFullDiskAtStartIsReportedAndPassesWhenSpaceIsFreed) {
  const std::string mount = testing::temp_dir("full-disk");
  if (::geteuid() != 0 || std::system(("mount -t tmpfs -o size=4m tmpfs " + mount + " 2>/dev/null").c_str()) != 0) {
    GTEST_SKIP() << "cannot mount a tmpfs here";
  }
  struct Unmount {  // however the test ends
    std::string at;
    ~Unmount() {
      if (std::system(("umount " + at + " 2>/dev/null").c_str()) == 0) std::filesystem::remove_all(at);
    }
  } unmount{mount};
  const std::string data = mount + "/data";
  const std::vector<std::string> args{"--data-dir", data, "--think-threads", "1"};
  {
    ServerProcess server(args);
    ClientOptions o = small_client(server.url(), 33);
    o.client_id = kClient + 1;  // another robot's
    Client first(o);
    ASSERT_TRUE(first.wait_for_server(30s));
    learn_some(first, 200);
    ASSERT_TRUE(testing::eventually(30s, [&] { return first.stats().durable_acknowledged == 200; }));
  }  // stopped: its log and snapshot are on the disk
  {  // the disk fills
    std::ofstream filler(mount + "/filler", std::ios::binary);
    const std::vector<char> block(1 << 16, 0);
    while (filler.write(block.data(), static_cast<std::streamsize>(block.size()))) {
    }
  }
  ServerProcess server(args);  // starts: a full disk is a fault that passes
  const std::uint16_t http = server.http();
  ASSERT_TRUE(testing::eventually(30s, [&] {
    const auto s = session_status(http, 33);
    return !s.is_null() && s["restored_experiences"] == 200;
  }));
  ClientOptions o = small_client(server.url(), 33);
  o.client_id = kClient;  // the one logged() reads
  Client second(o);
  ASSERT_TRUE(second.wait_for_server(30s));
  learn_some(second, 2000);  // about 80 kB: more than the slack of the log's last page
  ASSERT_TRUE(testing::eventually(30s, [&] {
    const auto s = session_status(http, 33);
    return !s.is_null() && s["experiences"] == 2200 && s["log_errors"].get<std::uint64_t>() > 0;
  })) << session_status(http, 33).dump();
  const auto full = session_status(http, 33);
  EXPECT_NE(testing::http_get(http, "/healthz").find("cannot persist"), std::string::npos);
  EXPECT_NE(full["health"].get<std::string>().find("No space left"), std::string::npos) << full["health"];
  const std::uint64_t durable = second.stats().durable_acknowledged;
  EXPECT_LT(durable, 2000u) << "acknowledged as durable on a full disk";
  EXPECT_LE(durable + 200, full["persisted"].get<std::uint64_t>()) << "acknowledged beyond the disk";
  std::filesystem::remove(mount + "/filler");
  ASSERT_TRUE(testing::eventually(30s, [&] { return second.stats().durable_acknowledged == 2000; }));
  // The snapshot's next write (every --persist-ms) succeeds too.
  EXPECT_TRUE(testing::eventually(30s, [&] { return testing::http_get(http, "/healthz") == "ok\n"; }))
      << testing::http_get(http, "/healthz");
  server.child().signal(SIGTERM);
  EXPECT_EQ(server.child().wait(), 0);
  const Logged on_disk = logged(data, 33);
  EXPECT_EQ(on_disk.numbers.size(), 2000u);  // every one of the second robot's
  EXPECT_EQ(on_disk.duplicates, 0u);
}

// Out of descriptors (RLIMIT_NOFILE 64, via prlimit, and 150 idle HTTP connections held open): the
// server backs off instead of spinning or aborting, ingest and the log's rotation go on failing
// and retrying, nothing unwritten is acknowledged, and once the connections close it serves again.
TEST(Durability, RunningOutOfDescriptorsEndsNothing) {
  namespace asio = boost::asio;
  const std::string data = testing::temp_dir("nofile");
  testing::ServerProcess server({"--data-dir", data, "--think-threads", "1"}, 0, {"/usr/bin/prlimit", "--nofile=64:64"},
                                "error");
  testing::Child& child = server.child();
  const std::uint16_t udp = server.udp(), http = server.http();
  ClientOptions o = small_client("udp://127.0.0.1:" + std::to_string(udp), 33);
  o.parameters.replay_capacity = 50;  // the log rotates every 50 records: it needs new descriptors
  Client client(o);
  ASSERT_TRUE(client.wait_for_server(5s));
  // 150 idle connections from 30 loopback addresses (the server takes 8 from one address), each
  // opened again when the server closes it at its request deadline, until `holding` ends.
  std::atomic<bool> holding{true};
  std::thread holder([&] {
    asio::io_context io;
    std::vector<std::unique_ptr<asio::ip::tcp::socket>> idle(150);
    while (holding) {
      for (std::size_t i = 0; i < idle.size(); ++i) {
        boost::system::error_code ec;
        if (idle[i]) {
          char byte = 0;
          idle[i]->read_some(asio::buffer(&byte, 1), ec);
          if (ec == asio::error::would_block) continue;  // still open
        }
        idle[i] = std::make_unique<asio::ip::tcp::socket>(io);
        idle[i]->open(asio::ip::tcp::v4(), ec);
        if (!ec) idle[i]->bind({asio::ip::make_address("127.0.0." + std::to_string(2 + i % 30)), 0}, ec);
        if (!ec) idle[i]->connect({asio::ip::make_address("127.0.0.1"), http}, ec);
        if (!ec) idle[i]->non_blocking(true, ec);
      }
      std::this_thread::sleep_for(20ms);
    }
  });
  struct Stop {  // the holder ends however the test does
    std::atomic<bool>& holding;
    std::thread& holder;
    ~Stop() {
      holding = false;
      if (holder.joinable()) holder.join();
    }
  } stop{holding, holder};
  // The server has taken every descriptor it may (prlimit execs it: the same process).
  const auto descriptors = [&] {
    std::size_t n = 0;
    for ([[maybe_unused]] const auto& e :
         std::filesystem::directory_iterator("/proc/" + std::to_string(child.pid()) + "/fd")) {
      ++n;
    }
    return n;
  };
  ASSERT_TRUE(testing::eventually(5s, [&] { return descriptors() >= 62; })) << descriptors();
  learn_some(client, 1000);
  std::this_thread::sleep_for(300ms);
  const std::uint64_t durable_while_starved = client.stats().durable_acknowledged;
  holding = false;  // the descriptors come back
  holder.join();
  ASSERT_TRUE(testing::eventually(10s, [&] {
    const auto s = session_status(http, 33);
    return !s.is_null() && s["experiences"] == 1000 && client.stats().durable_acknowledged == 1000;
  })) << client.stats().durable_acknowledged << " durable; " << durable_while_starved << " while starved";
  // Health comes back with the next snapshot written (every --persist-ms) if one failed meanwhile.
  EXPECT_TRUE(testing::eventually(5s, [&] { return testing::http_get(http, "/healthz") == "ok\n"; }))
      << testing::http_get(http, "/healthz");
  child.signal(SIGTERM);
  EXPECT_EQ(child.wait(), 0);  // it lived through it
  const Logged on_disk = logged(data, 33);
  for (std::uint64_t n = 950; n < 1000; ++n) EXPECT_TRUE(on_disk.numbers.count(n)) << n;  // the newest 50..100 kept
  std::filesystem::remove_all(data);
}

TEST(Durability, AnUnusableDataDirectoryStopsTheServerWithStatusOne) {
  const std::string data = testing::temp_dir("readonly");
  if (::geteuid() == 0) GTEST_SKIP() << "root writes anywhere: the permission check cannot fail";
  ASSERT_EQ(::chmod(data.c_str(), 0500), 0);
  testing::Child server({WIREFIT_SERVER_BIN, "--listen", "127.0.0.1:0", "--http", "", "--data-dir", data, "--key",
                        testing::test_key_file()});
  auto [code, out] = server.finish(10s);
  EXPECT_EQ(code, 1);
  ::chmod(data.c_str(), 0700);
  std::filesystem::remove_all(data);
}

TEST(Durability, ADataDirectoryThatIsAFileStopsTheServerWithStatusOne) {
  const std::string data = testing::temp_dir("notadir") + "/file";
  { std::ofstream(data) << "x"; }
  testing::Child server({WIREFIT_SERVER_BIN, "--listen", "127.0.0.1:0", "--http", "", "--data-dir", data, "--key",
                        testing::test_key_file()});
  auto [code, out] = server.finish(10s);
  EXPECT_EQ(code, 1);
}

}  // namespace
}  // namespace wirefit
