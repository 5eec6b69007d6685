#pragma once
// Helpers of the multi-process tests: start wirefit-server and wirefit-sim
// as child processes, read the ports a server picked, and fetch its HTTP
// endpoints. Everything is on 127.0.0.1 and every wait is bounded.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it
#include <boost/asio.hpp>
#include <vector>

#include "../support/eventually.hpp"
#include "../support/keys.hpp"
#include "wirefit/client.hpp"

extern char** environ;

namespace wirefit::testing {

/// A child process with its stdout on a pipe.
class Child {
 public:
  explicit Child(const std::vector<std::string>& argv) {
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, out[0]);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    if (posix_spawn(&pid_, args[0], &actions, nullptr, args.data(), environ) != 0) {
      throw std::runtime_error("cannot start " + argv[0]);
    }
    posix_spawn_file_actions_destroy(&actions);
    close(out[1]);
    out_ = out[0];
  }
  ~Child() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ >= 0) close(out_);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  /// Read one line of stdout within `timeout`; nullopt on timeout or EOF.
  std::optional<std::string> line(std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (true) {
      if (const auto nl = buffered_.find('\n'); nl != std::string::npos) {
        std::string l = buffered_.substr(0, nl);
        buffered_.erase(0, nl + 1);
        return l;
      }
      if (!read_more(until)) return std::nullopt;
    }
  }

  /// All remaining stdout and the exit status, waiting at most `timeout` (then SIGKILL, status -1).
  std::pair<int, std::string> finish(std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (read_more(until)) {
    }
    std::string all = std::move(buffered_);
    buffered_.clear();
    int status = 0;
    // Stdout closed (or the time is up): wait for the exit until the deadline.
    while (waitpid(pid_, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() >= until) {
        kill(pid_, SIGKILL);
        waitpid(pid_, &status, 0);
        pid_ = -1;
        return {-1, all};
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    pid_ = -1;
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, all};
  }

  void signal(int sig) { if (pid_ > 0) kill(pid_, sig); }
  pid_t pid() const { return pid_; }
  /// Wait for exit after a signal; the exit status (or -signal).
  int wait() {
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
  }

 private:
  // Append what stdout has before `until`; false on timeout or EOF.
  bool read_more(std::chrono::steady_clock::time_point until) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{out_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left.count())) <= 0) return false;
    char chunk[4096];
    const ssize_t n = read(out_, chunk, sizeof chunk);
    if (n <= 0) return false;
    buffered_.append(chunk, static_cast<std::size_t>(n));
    return true;
  }

  pid_t pid_ = -1;
  int out_ = -1;
  std::string buffered_;
};

/// wirefit-server on loopback, with the ports it picked.
class ServerProcess {
 public:
  /// `prefix` runs the server under another command (e.g. prlimit with its options).
  explicit ServerProcess(std::vector<std::string> extra, std::uint16_t udp_port = 0,
                         std::vector<std::string> prefix = {}, const std::string& log_level = "warn") {
    std::vector<std::string> argv = std::move(prefix);
    for (std::string a : {std::string(WIREFIT_SERVER_BIN), std::string("--listen"),
                          "127.0.0.1:" + std::to_string(udp_port), std::string("--http"), std::string("127.0.0.1:0"),
                          std::string("--log-level"), log_level}) {
      argv.push_back(std::move(a));
    }
    argv.insert(argv.end(), extra.begin(), extra.end());
    // Keyed (PROTOCOL.md §8) with the tests' master key unless told otherwise.
    const auto given = [&](const char* option) { return std::find(extra.begin(), extra.end(), option) != extra.end(); };
    if (!given("--insecure") && !given("--key") && !given("--shared-key") && !given("--session-key")) {
      argv.insert(argv.end(), {"--key", test_key_file()});
    }
    child_ = std::make_unique<Child>(argv);
    const auto l = child_->line(std::chrono::seconds(10));
    if (!l || std::sscanf(l->c_str(), "listening udp %hu http %hu", &udp_, &http_) != 2) {
      throw std::runtime_error("wirefit-server did not start: " + l.value_or("(no output)"));
    }
  }
  std::uint16_t udp() const { return udp_; }
  std::uint16_t http() const { return http_; }
  std::string url() const { return "udp://127.0.0.1:" + std::to_string(udp_); }
  Child& child() { return *child_; }

 private:
  std::unique_ptr<Child> child_;
  std::uint16_t udp_ = 0, http_ = 0;
};

/// A remote client of these sizes for `session` of the server at `url`, keyed with the session's
/// robot key and, explicitly, unpinned: these servers do not sign (ClientServerSecurity and
/// ClientServerKeyHolder pin). Unscaled (ScalingMode::none), so that it thinks from its first
/// experience.
inline ClientOptions keyed_client(const std::string& url, std::uint32_t session, int state_size, int action_size) {
  ClientOptions o;
  o.parameters.scaling.mode = ScalingMode::none;
  o.state_size = state_size;
  o.action_size = action_size;
  o.servers = {url};
  o.key = robot_key(session);
  o.unpinned = true;
  o.session = session;
  return o;
}

/// GET http://127.0.0.1:port/path; the body ("" on failure).
inline std::string http_get(std::uint16_t port, const std::string& path) {
  namespace asio = boost::asio;
  try {
    asio::io_context io;
    asio::ip::tcp::socket s(io);
    s.connect({asio::ip::make_address("127.0.0.1"), port});
    const std::string request = "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
    asio::write(s, asio::buffer(request));
    std::string response;
    boost::system::error_code ec;
    char chunk[8192];
    for (std::size_t n; (n = s.read_some(asio::buffer(chunk), ec)) > 0 || !ec;) response.append(chunk, n);
    const auto body = response.find("\r\n\r\n");
    return body == std::string::npos ? "" : response.substr(body + 4);
  } catch (const std::exception&) {
    return "";
  }
}

/// The value of one Prometheus sample (`name{labels}` exactly as printed); -1 when absent.
inline double metric(const std::string& text, const std::string& sample) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(sample + " ", 0) == 0) return std::stod(line.substr(sample.size() + 1));
  }
  return -1;
}

/// A fresh directory under the test's temporary directory.
inline std::string temp_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("wirefit-" + name + "-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

/// A robot-like control loop at a fixed period around a Client: act on a
/// changing 7-component state, learn every step. `noise`: random states, the
/// reward -|x'0| of the next one, which no Q function predicts better than
/// its mean; `learnable`: every step a terminal one rewarded -|u0 - x0|, a
/// function of the state and the action that thinking fits. Counts the acts, the acts
/// that failed or gave a non-finite action (`errors`, and then no learn),
/// the learns refused, the periods it woke more than half a period late and
/// the worst lateness.
class ActLoop {
 public:
  enum class Rewards { noise, learnable };
  ActLoop(Client& client, std::chrono::microseconds period, Rewards rewards = Rewards::noise)
      : client_(client), period_(period), rewards_(rewards) {
    thread_ = std::thread([this] { run(); });
  }
  ~ActLoop() { stop(); }
  ActLoop(const ActLoop&) = delete;
  ActLoop& operator=(const ActLoop&) = delete;
  void stop() {
    running_ = false;
    if (thread_.joinable()) thread_.join();
  }
  std::uint64_t acts() const { return acts_.load(); }
  std::uint64_t errors() const { return errors_.load(); }
  std::uint64_t learn_errors() const { return learn_errors_.load(); }
  std::uint64_t overruns() const { return overruns_.load(); }
  double worst_lateness_ms() const { return static_cast<double>(worst_ns_.load()) * 1e-6; }
  void reset_lateness() { worst_ns_ = 0; }

 private:
  void run() {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<double> state(7), next(7), action(2);
    for (double& x : state) x = u(rng);
    auto due = std::chrono::steady_clock::now();
    while (running_) {
      due += period_;
      std::this_thread::sleep_until(due);
      const auto late = std::chrono::steady_clock::now() - due;
      worst_ns_ = std::max<std::int64_t>(worst_ns_.load(), late.count());
      if (late > period_ / 2) overruns_++;
      if (client_.act(state, action) != Status::ok || !std::isfinite(action[0])) {
        errors_++;
        continue;
      }
      acts_++;
      for (double& x : next) x = u(rng);
      const Status learned = rewards_ == Rewards::noise
                                 ? client_.learn({state, action, next, -std::abs(next[0])})
                                 : client_.learn({state, action, {}, -std::abs(action[0] - state[0]), true});
      if (learned != Status::ok) learn_errors_++;
      state = next;
    }
  }
  Client& client_;
  std::chrono::microseconds period_;
  Rewards rewards_;
  std::thread thread_;
  std::atomic<bool> running_{true};
  std::atomic<std::uint64_t> acts_{0}, errors_{0}, learn_errors_{0}, overruns_{0};
  std::atomic<std::int64_t> worst_ns_{0};
};

}  // namespace wirefit::testing
