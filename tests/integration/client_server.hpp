#pragma once
// What the multi-process client/server tests share (client_server_test.cpp, robustness_test.cpp,
// security_test.cpp): running wirefit-sim, reading /status, raw HELLOs, client shapes, a fake
// server. Real processes on 127.0.0.1, ephemeral ports, bounded in count and time.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <thread>

#include "harness.hpp"
#include "wirefit/client.hpp"
#include "wirefit/proto/byte_io.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/common/statistics.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/proto/snapshot.hpp"
#include "wirefit/server/server.hpp"

namespace wirefit::client_server {

using namespace std::chrono_literals;
using testing::Child;
using testing::ServerProcess;

inline nlohmann::json last_json_line(const std::string& out) {
  const auto end = out.find_last_not_of('\n');
  const auto start = out.rfind('\n', end);
  return nlohmann::json::parse(out.substr(start == std::string::npos ? 0 : start + 1));
}

inline nlohmann::json run_sim(const std::vector<std::string>& args, std::chrono::seconds timeout = 120s) {
  std::vector<std::string> argv{WIREFIT_SIM_BIN};
  argv.insert(argv.end(), args.begin(), args.end());
  if (std::find(args.begin(), args.end(), "--agent") != args.end() &&
      std::find(args.begin(), args.end(), "--insecure") == args.end()) {
    argv.insert(argv.end(), {"--master-key", testing::test_key_file()});  // a key per run's session
    // These servers do not sign, unless the run pins one.
    if (std::find(args.begin(), args.end(), "--server-key") == args.end()) argv.push_back("--unpinned");
  }
  argv.push_back("--json");
  Child sim(argv);
  auto [code, out] = sim.finish(timeout);
  if (code != 0) throw std::runtime_error("wirefit-sim exited " + std::to_string(code));
  return last_json_line(out);
}

inline nlohmann::json status_of(const ServerProcess& server) {
  const std::string body = testing::http_get(server.http(), "/status");
  return body.empty() ? nlohmann::json{} : nlohmann::json::parse(body);
}

inline nlohmann::json session_of(const nlohmann::json& status, std::uint32_t id) {
  if (!status.contains("sessions")) return {};
  for (const auto& s : status["sessions"]) {
    if (s["session"] == id) return s;
  }
  return {};
}

// PROTOCOL.md §8: a raw HELLO as a client sends it from `socket`: the first
// is answered with the server's cookie, the second echoes it. Returns the
// datagram that echoed it (empty if no cookie came). Other datagrams that
// arrive meanwhile are read and dropped.
inline std::vector<std::uint8_t> hello_with_cookie(boost::asio::ip::udp::socket& socket,
                                            const boost::asio::ip::udp::endpoint& to, std::uint32_t session,
                                            std::uint32_t sender, proto::Hello hello, std::uint64_t& sequence,
                                            const proto::Key* key = nullptr) {
  if (key == nullptr) key = &testing::robot_key(session);  // the session's robot key unless told
  std::vector<std::uint8_t> payload, datagram;
  proto::encode_hello(hello, payload);
  proto::encode_message(proto::MessageType::hello, session, sender, sequence++, payload, datagram, key);
  socket.send_to(boost::asio::buffer(datagram), to);
  std::array<std::uint8_t, 65536> buffer{};
  socket.non_blocking(true);
  proto::CookieAnswer cookie;
  std::vector<std::uint8_t> plain(proto::kMaxDatagram);
  const bool answered = testing::eventually(10s, [&] {
    boost::system::error_code ec;
    boost::asio::ip::udp::endpoint from;
    const std::size_t n = socket.receive_from(boost::asio::buffer(buffer), from, 0, ec);
    proto::DatagramView d;
    return !ec && proto::decode_datagram(std::span(buffer.data(), n), d) == proto::DecodeError::ok &&
           d.header.type == proto::MessageType::cookie && d.header.session == session &&
           proto::unseal(d, key, plain) == proto::DecodeError::ok &&
           proto::decode_cookie(d.payload, cookie) == proto::DecodeError::ok && cookie.challenge == hello.challenge;
  });
  socket.non_blocking(false);
  if (!answered) return {};
  hello.cookie = cookie.cookie;
  proto::encode_hello(hello, payload);
  proto::encode_message(proto::MessageType::hello, session, sender, sequence++, payload, datagram, key);
  socket.send_to(boost::asio::buffer(datagram), to);
  return datagram;
}

// A server's signing seed in a fresh owner-only file (wirefit-keygen --signing's format), named
// after `tag` and this process; "" when it cannot be written.
inline std::string signing_seed_file(const std::string& tag, const proto::Key& seed) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("wirefit-" + tag + "-" + std::to_string(::getpid()))).string();
  std::filesystem::remove(path);
  return proto::write_key_file(path, seed).empty() ? path : std::string();
}

// A client of 3 states and 1 action for session `session` of the server at `url`.
inline ClientOptions small_client(const std::string& url, std::uint32_t session) {
  return testing::keyed_client(url, session, 3, 1);
}

// A small_client learns `n` experiences that differ in their first state
// component, never waiting.
inline void learn_varied(Client& client, int n) {
  std::vector<double> s{0.1, 0.2, 0.3}, a{0.5};
  for (int i = 0; i < n; ++i) {
    s[0] = std::sin(0.1 * i);
    ASSERT_EQ(client.learn({s, a, s, -0.1}), Status::ok);
  }
}

inline ClientOptions boat_sized(const std::string& url, std::uint32_t session) {
  ClientOptions o = testing::keyed_client(url, session, 7, 2);
  o.parameters.replay_capacity = 5000;
  o.parameters.divergence.mode = DivergenceMode::off;
  o.server_timeout = std::chrono::milliseconds(500);
  return o;
}

// The resident memory of a process, from /proc/PID/status (VmRSS), in bytes.
inline std::size_t resident_bytes(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  std::size_t kib = 0;
  while (in >> key) {
    if (key == "VmRSS:") {
      in >> kib;
      return kib << 10;
    }
  }
  return 0;
}

// 5. Lost, duplicated and reordered chunks, corrupt and wrong-shape snapshots:
// the client only ever applies a whole snapshot that was sent.
// A stand-in for a think server on a loopback port: it learns a client's
// address from the client's (keyed) HELLO and sends it datagrams.
class FakeServer {
 public:
  FakeServer() : socket_(io_, udp::endpoint(boost::asio::ip::make_address("127.0.0.1"), 0)) { socket_.non_blocking(true); }
  std::string url() const { return "udp://127.0.0.1:" + std::to_string(socket_.local_endpoint().port()); }
  /// A boat-shaped client of session 3 with a small network (hidden 6, one layer, wires 4), following this server.
  ClientOptions client_options() const {
    ClientOptions o = boat_sized(url(), 3);
    o.parameters.hidden = 6;
    o.parameters.modern.hidden2 = 0;
    o.parameters.wires = 4;
    return o;
  }
  /// Waits for a HELLO of the client (one whose challenge is not `not_this`, when given) and keeps it.
  bool heard_hello(const std::array<std::uint8_t, 16>* not_this = nullptr) {
    return testing::eventually(3s, [&] {
      boost::system::error_code ec;
      const std::size_t n = socket_.receive_from(boost::asio::buffer(buffer_), client_at_, 0, ec);
      proto::DatagramView d;
      if (ec || proto::decode_datagram(std::span(buffer_.data(), n), d) != proto::DecodeError::ok ||
          proto::unseal(d, &testing::robot_key(3), plain_) != proto::DecodeError::ok ||
          d.header.type != proto::MessageType::hello || proto::decode_hello(d.payload, hello_) != proto::DecodeError::ok) {
        return false;
      }
      client_id_ = d.header.sender;
      return not_this == nullptr || hello_.challenge != *not_this;
    });
  }
  /// Reads every datagram waiting; how many were the client's HELLOs.
  std::size_t drain_hellos() {
    std::size_t hellos = 0;
    while (true) {
      boost::system::error_code ec;
      const std::size_t n = socket_.receive_from(boost::asio::buffer(buffer_), client_at_, 0, ec);
      if (ec) return hellos;
      proto::DatagramView d;
      if (proto::decode_datagram(std::span(buffer_.data(), n), d) == proto::DecodeError::ok &&
          d.header.type == proto::MessageType::hello) {
        ++hellos;
      }
    }
  }
  /// The client's last HELLO and its sender id.
  const proto::Hello& hello() const { return hello_; }
  std::uint32_t client_id() const { return client_id_; }
  void send(const std::vector<std::uint8_t>& datagram) { socket_.send_to(boost::asio::buffer(datagram), client_at_); }
  /// A message of session 3 from `sender` (42 unless told), tagged with `key` (session 3's key unless told).
  void send(proto::MessageType type, const std::vector<std::uint8_t>& payload, std::uint32_t sender = 42,
            const proto::Key* key = &testing::robot_key(3)) {
    std::vector<std::uint8_t> d;
    proto::encode_message(type, 3, sender, sequence_++, payload, d, key);
    last_ = d;
    send(d);
  }
  /// The datagram sent last.
  const std::vector<std::uint8_t>& last() const { return last_; }
  /// A server's answer to the client's HELLO for a boat-shaped learner with these parameters.
  static proto::Hello answer_hello(const LearnerParameters& parameters) {
    proto::Hello answer;
    answer.state_size = 7;
    answer.action_size = 2;
    answer.role = 1;
    answer.parameters = parameters;
    return answer;
  }
  /// The same, encoded.
  static std::vector<std::uint8_t> answer(const LearnerParameters& parameters) {
    std::vector<std::uint8_t> payload;
    proto::encode_hello(answer_hello(parameters), payload);
    return payload;
  }

 private:
  using udp = boost::asio::ip::udp;
  boost::asio::io_context io_;
  udp::socket socket_;
  udp::endpoint client_at_;
  std::array<std::uint8_t, 65536> buffer_{};
  std::vector<std::uint8_t> plain_ = std::vector<std::uint8_t>(proto::kMaxDatagram);
  std::uint64_t sequence_ = 0;
  proto::Hello hello_;
  std::uint32_t client_id_ = 0;
  std::vector<std::uint8_t> last_;
};

}  // namespace wirefit::client_server
