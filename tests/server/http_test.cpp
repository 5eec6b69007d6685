// The HTTP endpoint's request handling, without a socket: the bytes of a
// request answered as a connection answers them (Server::http_answer).
#include <gtest/gtest.h>

#include <string>

#include "wirefit/server/server.hpp"

namespace wirefit::server {
namespace {

TEST(Http, RequestsAreAnsweredByRouteAndGarbageGetsNothing) {
  ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.http = "";
  o.insecure = true;
  o.think_threads = 1;
  const Server server(o);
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

}  // namespace
}  // namespace wirefit::server
