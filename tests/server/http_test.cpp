// The HTTP endpoint's request handling, without a socket: the bytes of a
// request answered as a connection answers them (Server::http_answer).
#include <gtest/gtest.h>

#include <cctype>
#include <nlohmann/json.hpp>
#include <string>

#include "../support/eventually.hpp"
#include "wirefit/client.hpp"
#include "wirefit/server/server.hpp"

namespace wirefit::server {
namespace {

// An in-process server without keys or an HTTP port, for Server::http_answer.
ServerOptions answering_options() {
  ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.http = "";
  o.insecure = true;
  o.think_threads = 1;
  return o;
}

TEST(Http, RequestsAreAnsweredByRouteAndGarbageGetsNothing) {
  const Server server(answering_options());
  const auto get = [&](const std::string& target) {
    return server.http_answer("GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  };
  const std::string health = get("/healthz");
  EXPECT_EQ(health.rfind("HTTP/1.1 200 OK\r\n", 0), 0u) << health;
  EXPECT_NE(health.find("\r\n\r\nok\n"), std::string::npos) << health;
  EXPECT_NE(get("/status").find("\"authentication\":\"off\""), std::string::npos);
  EXPECT_NE(get("/metrics").find("wirefit_datagrams_received_total 0"), std::string::npos);
  EXPECT_EQ(get("/nothing-here").rfind("HTTP/1.1 404", 0), 0u);
  const std::string post = server.http_answer("POST /status HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\n\r\nhi");
  EXPECT_EQ(post.rfind("HTTP/1.1 405", 0), 0u) << post;
  EXPECT_EQ(server.http_answer(""), "");
  EXPECT_EQ(server.http_answer("GET /status HTTP/1.1\r\nHost: x\r\n"), "");  // headers not finished
  EXPECT_EQ(server.http_answer("\x01\x02 not http\r\n\r\n"), "");
  EXPECT_EQ(server.http_answer("GET /status HTTP/1.1\r\nContent-Length: 99999999999\r\n\r\n"), "");  // over the body limit
}

// /status's detail about peers (the clients heard: sender ids, addresses) goes to loopback, or
// elsewhere only with the operator's token; a wrong, short or malformed token gets none, and
// everything else of /status is the same.
TEST(Http, PeerDetailGoesToLoopbackOrTheOperatorsTokenOnly) {
  ServerOptions o = answering_options();
  const proto::Key token = proto::random_key();
  o.http_token = token;
  Server server(o);
  server.start();
  ClientOptions c;
  c.state_size = 3;
  c.action_size = 1;
  c.parameters.replay_capacity = 1000;
  c.servers = {"udp://127.0.0.1:" + std::to_string(server.udp_port())};
  c.insecure = true;
  c.session = 5;
  c.client_id = 5150;
  Client robot(c);
  ASSERT_TRUE(robot.wait_for_server(std::chrono::seconds(30)));
  static constexpr char digits[] = "0123456789abcdef";
  std::string hex;
  for (const std::uint8_t b : token) hex += {digits[b >> 4], digits[b & 15]};
  const auto status = [&](bool loopback, const std::string& authorization) {
    const std::string answer = server.http_answer(
        "GET /status HTTP/1.1\r\nHost: x\r\n" + (authorization.empty() ? "" : "Authorization: " + authorization + "\r\n") +
            "\r\n",
        loopback);
    const auto body = answer.find("\r\n\r\n");
    EXPECT_NE(body, std::string::npos) << answer;
    return nlohmann::json::parse(answer.substr(body + 4));
  };
  // The clients heard are listed once a heartbeat round has run.
  ASSERT_TRUE(testing::eventually(std::chrono::seconds(30), [&] {
    const nlohmann::json j = status(true, "");
    return j["sessions"].size() == 1 && j["sessions"][0]["clients_heard"].size() == 1;
  }));
  EXPECT_EQ(status(true, "")["sessions"][0]["clients_heard"][0]["sender"], 5150);
  EXPECT_FALSE(status(false, "")["sessions"][0].contains("clients_heard"));
  EXPECT_EQ(status(false, "")["sessions"][0]["clients"], 1) << "how many, not who";
  EXPECT_EQ(status(false, "Bearer " + hex)["sessions"][0]["clients_heard"][0]["sender"], 5150);
  EXPECT_EQ(status(true, "")["peer_detail"], true);
  EXPECT_EQ(status(false, "")["peer_detail"], false);
  EXPECT_EQ(status(false, "Bearer " + hex)["peer_detail"], true);
  std::string upper = hex;
  for (char& d : upper) d = static_cast<char>(std::toupper(static_cast<unsigned char>(d)));
  EXPECT_EQ(status(false, "Bearer " + upper)["peer_detail"], true) << "hexadecimal digits in either case";
  std::string wrong = hex;
  wrong[63] = wrong[63] == '0' ? '1' : '0';
  EXPECT_EQ(status(false, "Bearer " + wrong)["peer_detail"], false);
  EXPECT_EQ(status(false, "Bearer " + hex.substr(0, 62))["peer_detail"], false);
  EXPECT_EQ(status(false, "Basic " + hex)["peer_detail"], false);
  EXPECT_EQ(status(false, hex)["peer_detail"], false);
  server.stop();
  nlohmann::json outside = status(false, ""), inside = status(true, "");
  for (auto* j : {&outside, &inside}) {
    j->erase("peer_detail");
    j->erase("uptime_seconds");
  }
  inside["sessions"][0].erase("clients_heard");
  EXPECT_EQ(outside, inside);
}

}  // namespace
}  // namespace wirefit::server
