// Sessions are made off the receiving thread (PROTOCOL.md §4, admission):
// while a new session's files cannot be opened (a disk that hangs, here a
// Disk whose open blocks for that session's directory until released), the
// server goes on receiving and storing the experiences of the sessions it
// has, and it answers the new session's robot once the session exists.
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "../support/eventually.hpp"
#include "../support/keys.hpp"
#include "wirefit/client.hpp"
#include "wirefit/server/disk.hpp"
#include "wirefit/server/server.hpp"

namespace wirefit {
namespace {

using namespace std::chrono_literals;

// Blocks every open under a directory whose path contains `held` until released (or 60 s pass,
// so that a failing test still stops by itself).
class HeldDisk final : public server::Disk {
 public:
  explicit HeldDisk(std::string held) : held_(std::move(held)) {}
  int open(const char* path, int flags, int mode) override {
    if (std::strstr(path, held_.c_str()) != nullptr) {
      std::unique_lock lock(mutex_);
      waiting_ = true;
      changed_.notify_all();
      changed_.wait_for(lock, 60s, [&] { return released_; });
    }
    return Disk::open(path, flags, mode);
  }
  bool waiting() {
    std::lock_guard lock(mutex_);
    return waiting_;
  }
  void release() {
    std::lock_guard lock(mutex_);
    released_ = true;
    changed_.notify_all();
  }

 private:
  std::string held_;
  std::mutex mutex_;
  std::condition_variable changed_;
  bool waiting_ = false, released_ = false;
};

nlohmann::json session_status(const server::Server& s, std::uint32_t id) {
  const nlohmann::json status = nlohmann::json::parse(s.status());
  for (const auto& session : status["sessions"]) {
    if (session["session"] == id) return session;
  }
  return nullptr;
}

TEST(SessionCreation, AHangingDiskForANewSessionDoesNotStopTheOthers) {
  const auto dir = std::filesystem::temp_directory_path() / ("wirefit-creation-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  HeldDisk disk("session-77");
  server::set_disk(&disk);
  {
    server::ServerOptions so;
    so.key = testing::test_key();
    so.listen = "127.0.0.1:0";
    so.http = "";
    so.think_threads = 1;
    so.data_dir = dir.string();
    server::Server server(so);
    server.start();
    auto client_of = [&](std::uint32_t session) {
      ClientOptions o;
      o.state_size = 3;
      o.action_size = 1;
      o.parameters.replay_capacity = 1000;
      o.servers = {"udp://127.0.0.1:" + std::to_string(server.udp_port())};
      o.key = testing::robot_key(session);
      o.unpinned = true;  // this server does not sign
      o.session = session;
      return o;
    };
    Client robot(client_of(5));
    ASSERT_TRUE(robot.wait_for_server(30s));
    Client newcomer(client_of(77));
    ASSERT_TRUE(testing::eventually(30s, [&] { return disk.waiting(); }));  // its session is being made, and hangs
    EXPECT_EQ(nlohmann::json::parse(server.status())["sessions_pending"], 1);
    // Meanwhile session 5 is served: 500 experiences arrive and are stored.
    const std::vector<double> s{0.1, 0.2, 0.3}, a{0.5};
    for (int i = 0; i < 500; ++i) ASSERT_EQ(robot.learn({s, a, s, -0.1}), Status::ok);
    ASSERT_TRUE(testing::eventually(30s, [&] { return session_status(server, 5)["experiences"] == 500; }))
        << server.status();
    EXPECT_TRUE(disk.waiting());
    EXPECT_TRUE(session_status(server, 77).is_null());
    EXPECT_FALSE(newcomer.stats().server_alive);
    // The disk comes back: the session is made and its robot answered.
    disk.release();
    ASSERT_TRUE(newcomer.wait_for_server(30s));
    EXPECT_FALSE(session_status(server, 77).is_null());
    EXPECT_EQ(nlohmann::json::parse(server.status())["sessions_pending"], 0);
    server.stop();
  }
  server::set_disk(nullptr);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wirefit
