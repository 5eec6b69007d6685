// Robustness of the client/server form (PROTOCOL.md §3, bounded cost): damaged datagrams,
// memory budgets, datagrams before a HELLO, chunk chaos, floods and rate limits. Real
// processes on 127.0.0.1.
#include "client_server.hpp"

namespace wirefit {
namespace {

using namespace client_server;

// Bounded cost: what a session may cost is known from its HELLO and checked
// before anything is allocated. A HELLO asking for a 2.4 GB replay buffer
// creates nothing; 200 small sessions fill the memory budget and the rest
// are refused and counted; the replay buffers grow with what they store, so
// the server's resident memory stays under its budget.
TEST(ClientServerRobustness, HellosBeyondTheMemoryBudgetCreateNothing) {
  ServerProcess server({"--think-threads", "1", "--session-memory-mb", "64", "--memory-mb", "256"});
  namespace asio = boost::asio;
  asio::io_context io;
  asio::ip::udp::socket socket(io, asio::ip::udp::endpoint(asio::ip::udp::v4(), 0));
  const asio::ip::udp::endpoint to(asio::ip::make_address("127.0.0.1"), server.udp());
  const std::size_t rss_before = resident_bytes(server.child().pid());
  std::uint64_t sequence = 0;
  auto hello = [&](std::uint32_t session, std::uint32_t state_size, std::uint32_t capacity) {
    proto::Hello h;
    h.state_size = state_size;
    h.action_size = 1;
    h.parameters.replay_capacity = capacity;
    ASSERT_FALSE(hello_with_cookie(socket, to, session, 1000 + session, h, sequence).empty()) << session;
  };
  hello(1, 150, 1'000'000);  // (2*150 + 1 + 2) * 8 bytes * 1,000,000: 2.4 GB
  for (std::uint32_t s = 100; s < 300; ++s) hello(s, 3, 100'000);  // about 12 MB each, mostly the replay buffer
  nlohmann::json status;
  ASSERT_TRUE(testing::eventually(30s, [&] {
    status = status_of(server);
    return status["sessions"].size() + status["sessions_refused_memory"].get<std::size_t>() == 201;
  })) << status.dump();
  EXPECT_TRUE(session_of(status, 1).is_null());
  const std::size_t budget = std::size_t{256} << 20;
  EXPECT_EQ(status["memory_budget_bytes"], budget);
  std::size_t reserved = 0;
  for (const auto& s : status["sessions"]) {
    EXPECT_LE(s["memory_reserved_bytes"].get<std::size_t>(), std::size_t{64} << 20);
    EXPECT_LT(s["replay_bytes"].get<std::size_t>(), std::size_t{1} << 20);  // nothing stored yet: lazy
    reserved += s["memory_reserved_bytes"].get<std::size_t>();
  }
  EXPECT_EQ(status["memory_reserved_bytes"], reserved);
  EXPECT_LE(reserved, budget);
  EXPECT_GT(reserved + (std::size_t{12} << 20), budget);  // the budget, not another limit, stopped it
  EXPECT_GE(status["sessions"].size(), 10u);
  const std::size_t rss = resident_bytes(server.child().pid());
  std::printf("sessions %zu, reserved %zu MiB, resident %zu MiB (%zu MiB before)\n", status["sessions"].size(),
              reserved >> 20, rss >> 20, rss_before >> 20);
#if !defined(__SANITIZE_THREAD__)
  EXPECT_LT(rss, budget);  // ThreadSanitizer's shadow memory (several times the heap) is not the server's
#endif
}

// HELLO before anything: experiences and heartbeats from a sender that has
// sent no HELLO for the session from its address are refused and counted
// (not_admitted; of another shape, wrong_shape first), store nothing and get
// no reply; once it has sent its HELLO
// the same experiences are taken.
TEST(ClientServerRobustness, NothingIsTakenFromASenderBeforeItsHello) {
  ServerProcess server({"--think-threads", "1"});
  ClientOptions o = small_client(server.url(), 41);
  Client robot(o);  // creates the session
  ASSERT_TRUE(robot.wait_for_server(std::chrono::seconds(30)));
  namespace asio = boost::asio;
  asio::io_context io;
  asio::ip::udp::socket socket(io, asio::ip::udp::endpoint(asio::ip::udp::v4(), 0));
  const asio::ip::udp::endpoint to(asio::ip::make_address("127.0.0.1"), server.udp());
  std::uint64_t sequence = 0;
  auto send = [&](proto::MessageType type, const std::vector<std::uint8_t>& payload) {
    std::vector<std::uint8_t> d;
    proto::encode_message(type, 41, 777, sequence++, payload, d, &testing::robot_key(41));
    socket.send_to(asio::buffer(d), to);
  };
  std::vector<std::uint8_t> batch;
  proto::ExperienceBatchWriter w;
  w.begin(batch, 3, 1);
  const std::vector<double> s(3, 0.1), a(1, 0.2);
  for (int i = 0; i < 10; ++i) w.add({s, a, s, -0.5});
  std::vector<std::uint8_t> heartbeat;
  proto::encode_heartbeat({1, 10, 0, 0}, heartbeat);
  for (int i = 0; i < 5; ++i) send(proto::MessageType::experience_batch, batch);
  for (int i = 0; i < 3; ++i) send(proto::MessageType::heartbeat, heartbeat);
  ASSERT_TRUE(testing::eventually(30s, [&] { return status_of(server)["datagrams_rejected"]["not_admitted"] == 8; }))
      << status_of(server)["datagrams_rejected"].dump();
  // PROTOCOL.md §3: a batch of another shape is wrong_shape (check 11) before not_admitted (12).
  std::vector<std::uint8_t> wide;
  w.begin(wide, 4, 1);
  w.add({std::vector<double>(4, 0.1), a, std::vector<double>(4, 0.1), -0.5});
  send(proto::MessageType::experience_batch, wide);
  ASSERT_TRUE(testing::eventually(30s, [&] { return status_of(server)["datagrams_rejected"]["wrong_shape"] == 1; }))
      << status_of(server)["datagrams_rejected"].dump();
  EXPECT_EQ(status_of(server)["datagrams_rejected"]["not_admitted"], 8);
  auto session = session_of(status_of(server), 41);
  EXPECT_EQ(session["experiences"], 0);
  EXPECT_EQ(session["clients"], 1);  // the robot only
  EXPECT_EQ(socket.available(), 0u);   // no reply of any size
  proto::Hello hello;
  hello.state_size = 3;
  hello.action_size = 1;
  hello.parameters = o.parameters;
  ASSERT_FALSE(hello_with_cookie(socket, to, 41, 777, hello, sequence).empty());
  send(proto::MessageType::experience_batch, batch);
  ASSERT_TRUE(testing::eventually(30s, [&] { return session_of(status_of(server), 41)["experiences"] == 10; }));
  session = session_of(status_of(server), 41);
  EXPECT_EQ(session["clients"], 2);
  EXPECT_EQ(status_of(server)["datagrams_rejected"]["not_admitted"], 8);
  // An admitted key holder's absurd values (--max-magnitude, 1e6 by default) are refused and
  // counted, one by one; large but physical ones are taken.
  std::vector<std::uint8_t> huge;
  w.begin(huge, 3, 1, 10);
  for (const double v : {1e308, -1e7, 0.5, 1e5}) {
    w.add({std::vector<double>{v, 0.1, 0.1}, a, s, v == 0.5 ? 2e6 : -0.5});
  }
  send(proto::MessageType::experience_batch, huge);
  ASSERT_TRUE(testing::eventually(30s, [&] {
    const auto now = session_of(status_of(server), 41);  // `rejected` lists only the reasons seen
    return now["rejected"].value("out_of_limits", 0) == 3 && now["experiences"] == 11;
  })) << session_of(status_of(server), 41).dump();
}

TEST(ClientServerRobustness, DamagedDatagramsAreCountedByReasonAndServingGoesOn) {
  ServerProcess server({"--think-threads", "1", "--max-datagram", "2048"});
  namespace asio = boost::asio;
  asio::io_context io;
  asio::ip::udp::socket socket(io, asio::ip::udp::endpoint(asio::ip::udp::v4(), 0));
  const asio::ip::udp::endpoint to(asio::ip::make_address("127.0.0.1"), server.udp());
  auto send = [&](const std::vector<std::uint8_t>& d) { socket.send_to(asio::buffer(d), to); };

  proto::Hello hello;
  hello.state_size = 7;
  hello.action_size = 2;
  std::vector<std::uint8_t> payload, datagram;
  proto::encode_hello(hello, payload);
  proto::Header h;
  h.type = proto::MessageType::hello;
  h.session = 77;
  h.sender = 5;
  proto::encode_datagram(h, payload, datagram, &testing::robot_key(77));
  const std::map<std::string, int> sent{{"checksum_mismatch", 5}, {"truncated", 4}, {"unsupported_version", 3},
                                        {"unknown_session", 2}, {"oversize", 6}, {"bad_magic", 1},
                                        {"unknown_type", 2}, {"length_mismatch", 1}};
  for (int i = 0; i < 5; ++i) {
    auto d = datagram;
    d[40 + i] ^= 0x10;  // a flipped bit in the payload
    send(d);
  }
  for (int i = 0; i < 4; ++i) send(std::vector<std::uint8_t>(datagram.begin(), datagram.begin() + 10 + i));
  for (int i = 0; i < 3; ++i) {
    proto::Header v = h;
    v.version = static_cast<std::uint16_t>(i == 2 ? proto::kVersion + 1 : i + 3);  // versions 3 and 4, and one to come
    std::vector<std::uint8_t> d;
    proto::encode_datagram(v, payload, d, &testing::robot_key(77));
    send(d);
  }
  for (int i = 0; i < 2; ++i) {  // experiences for a session nobody announced
    proto::Header e = h;
    e.type = proto::MessageType::experience_batch;
    e.session = 999;
    proto::ExperienceBatchWriter w;
    std::vector<std::uint8_t> batch, d;
    w.begin(batch, 7, 2);
    const std::vector<double> s(7, 0.1), a(2, 0.2);
    w.add({s, a, s, 0.5});
    proto::encode_datagram(e, batch, d, &testing::robot_key(999));
    send(d);
  }
  for (int i = 0; i < 6; ++i) send(std::vector<std::uint8_t>(3000, 0x41));
  {
    auto d = datagram;
    d[0] ^= 1;
    send(d);
  }
  for (int i = 0; i < 2; ++i) {  // a valid CRC over an unknown type
    auto d = datagram;
    d[6] = static_cast<std::uint8_t>(9 + i);
    const std::uint32_t crc = crc32_of(std::span(d).first(d.size() - 4));
    for (int b = 0; b < 4; ++b) d[d.size() - 4 + b] = static_cast<std::uint8_t>(crc >> (8 * b));
    send(d);
  }
  {
    auto d = datagram;
    d.push_back(0);
    send(d);
  }
  std::string metrics;
  ASSERT_TRUE(testing::eventually(5s, [&] {
    metrics = testing::http_get(server.http(), "/metrics");
    return testing::metric(metrics, "wirefit_datagrams_rejected_total{reason=\"length_mismatch\"}") >= 1;
  })) << metrics;
  for (const auto& [reason, count] : sent) {
    EXPECT_EQ(testing::metric(metrics, "wirefit_datagrams_rejected_total{reason=\"" + reason + "\"}"), count)
        << reason;
  }
  EXPECT_EQ(testing::metric(metrics, "wirefit_sessions"), 0);  // nothing damaged created a session
  // The server still serves: a client's session learns and its weights arrive.
  Client client(boat_sized(server.url(), 78));
  testing::ActLoop loop(client, 2ms);
  EXPECT_TRUE(testing::eventually(5s, [&] { return client.stats().snapshots_applied >= 3; }));
  loop.stop();
  EXPECT_EQ(loop.errors(), 0u);
}

TEST(ClientServerRobustness, ChunkChaosNeverAppliesAPartialOrMixedSnapshot) {
  FakeServer fake;
  const ClientOptions o = fake.client_options();
  Client client(o);
  ASSERT_TRUE(fake.heard_hello());
  const auto send = [&](proto::MessageType type, const std::vector<std::uint8_t>& payload) { fake.send(type, payload); };
  send(proto::MessageType::hello, FakeServer::answer(o.parameters));

  LearnerParameters shape = o.parameters;
  shape.replay_capacity = 1;
  std::map<std::uint64_t, std::vector<double>> sent;  // id -> weights of every whole, valid snapshot
  sent[0] = client.snapshot().weights;
  std::mt19937_64 rng(17);
  auto make = [&](std::uint64_t id, bool corrupt, bool wrong_shape) {
    LearnerParameters p = shape;
    p.seed = id;
    if (wrong_shape) p.hidden = 7;
    Snapshot s = Learner(7, 2, p).snapshot();
    s.twin_weights.clear();  // as a server sends it: a robot acts on the first network only
    s.snapshot_id = id;
    std::vector<std::uint8_t> bytes = encode_snapshot(s);
    if (corrupt) bytes[bytes.size() / 2] ^= 0x04;
    else if (!wrong_shape) sent[id] = s.weights;
    return bytes;
  };
  std::uint64_t id = 100, corrupt_sent = 0, wrong_chunks = 0;
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<std::vector<std::uint8_t>> pieces;
    std::vector<std::vector<std::uint8_t>> encoded;
    const int kind = trial % 4;  // 0, 1: two valid snapshots mixed; 2: a corrupt one; 3: a wrong shape
    encoded.push_back(make(id++, kind == 2, kind == 3));
    if (kind < 2) encoded.push_back(make(id++, false, false));
    if (kind == 2) ++corrupt_sent;
    for (std::size_t k = 0; k < encoded.size(); ++k) {
      const auto chunks = proto::split_snapshot(encoded[k], id - encoded.size() + k, 200);
      for (const auto& c : chunks) {
        std::vector<std::uint8_t> p;
        proto::encode_snapshot_chunk(c, p);
        const double fate = std::uniform_real_distribution<double>(0, 1)(rng);
        if (kind < 2 && fate < 0.1) continue;  // lost
        pieces.push_back(p);
        if (fate > 0.8) pieces.push_back(p);   // duplicated
      }
    }
    if (kind == 3) wrong_chunks += pieces.size();
    std::shuffle(pieces.begin(), pieces.end(), rng);  // reordered and interleaved
    for (const auto& p : pieces) send(proto::MessageType::snapshot_chunk, p);
    std::this_thread::sleep_for(15ms);
    const Snapshot now = client.snapshot();
    const auto it = sent.find(now.snapshot_id);
    ASSERT_NE(it, sent.end()) << "applied an id that was never sent whole: " << now.snapshot_id;
    ASSERT_EQ(now.weights, it->second) << "applied weights differ from snapshot " << now.snapshot_id;
    std::vector<double> state(7, 0.3), action(2);
    ASSERT_EQ(client.act(state, action), Status::ok);
    ASSERT_TRUE(std::isfinite(action[0]) && std::isfinite(action[1]));
  }
  const ClientStats s = client.stats();
  EXPECT_GT(s.snapshots_applied, 5u);
  EXPECT_EQ(s.snapshots_refused, corrupt_sent);  // every whole corrupt one was refused
  // A snapshot of another shape has another size: its chunks are never assembled.
  EXPECT_EQ(s.chunks_wrong_size, wrong_chunks);
  EXPECT_GT(s.snapshots_abandoned, 0u);
}

// 10,000 keyed HELLOs from as many client ids, 10,000 keyed HELLOs for as
// many sessions, and 40,000 keyed snapshot chunks of every id and size at a
// client. The server's resident memory grows by less than 64 MiB (its
// client and session tables are bounded, nothing unkeyed is kept) and the
// client's by less than 8 MiB (it assembles only its own size, in a buffer
// allocated once); the robot of the flooded session is still served.
TEST(ClientServerRobustness, FloodsKeepTheServersAndTheClientsMemoryBounded) {
  ServerProcess server({"--think-threads", "1", "--max-sessions", "8", "--max-clients", "64"});
  Client robot(small_client(server.url(), 90));
  ASSERT_TRUE(robot.wait_for_server(std::chrono::seconds(30)));
  namespace asio = boost::asio;
  asio::io_context io;
  asio::ip::udp::socket attacker(io, asio::ip::udp::endpoint(asio::ip::udp::v4(), 0));
  const asio::ip::udp::endpoint to(asio::ip::make_address("127.0.0.1"), server.udp());
  const std::size_t server_before = resident_bytes(server.child().pid());
  const proto::Key wrong = proto::random_key();
  proto::Hello hello;
  hello.state_size = 3;
  hello.action_size = 1;
  hello.parameters = small_client(server.url(), 90).parameters;
  std::vector<std::uint8_t> payload, d;
  proto::encode_hello(hello, payload);
  std::uint64_t sequence = 0;
  const auto flood = [&](int n, auto&& make) {
    for (int i = 0; i < n; ++i) {
      make(i);
      attacker.send_to(asio::buffer(d), to);
      if (i % 200 == 199) std::this_thread::sleep_for(1ms);  // as fast as the server takes them, not faster
    }
  };
  flood(40000, [&](int i) {
    proto::encode_message(proto::MessageType::hello, static_cast<std::uint32_t>(i), 5000, sequence++, payload, d,
                          i % 2 ? &wrong : nullptr);
  });
  flood(10000, [&](int i) {
    proto::encode_message(proto::MessageType::hello, 90, 10000 + static_cast<std::uint32_t>(i), 0, payload, d,
                          &testing::robot_key(90));
  });
  flood(10000, [&](int i) {
    // Each under its session's key, as only the master's holder could make them.
    const auto session = 1000 + static_cast<std::uint32_t>(i);
    proto::encode_message(proto::MessageType::hello, session, 6000, sequence++, payload, d, &testing::robot_key(session));
  });
  nlohmann::json status;
  std::uint64_t received = 0;
  ASSERT_TRUE(testing::eventually(30s, [&] {  // until the server has taken what reached it
    status = status_of(server);
    const std::uint64_t now = status["datagrams_received"];
    const bool settled = now == received;
    received = now;
    return settled;
  }));
  const std::size_t server_after = resident_bytes(server.child().pid());
  std::printf("server: %llu datagrams taken, %zu sessions, resident %zu -> %zu KiB\n",
              static_cast<unsigned long long>(received), status["sessions"].size(), server_before >> 10,
              server_after >> 10);
  EXPECT_LE(status["sessions"].size(), 8u);
  EXPECT_LE(session_of(status, 90)["clients"].get<std::uint64_t>(), 64u);
  EXPECT_GE(status["datagrams_rejected"]["unauthenticated"].get<std::uint64_t>() +
                status["datagrams_rejected"]["bad_tag"].get<std::uint64_t>(),
            20000u);  // most of the 40,000 reached it
  EXPECT_LT(server_after, server_before + (std::size_t{64} << 20));
  const std::uint64_t applied = robot.stats().snapshots_applied;
  std::vector<double> s(3, 0.1), a(1);
  ASSERT_TRUE(testing::eventually(30s, [&] {
    robot.act(s, a);
    robot.learn({s, a, s, -0.1});
    return robot.stats().snapshots_applied > applied;
  }));

  // A chunk flood at a client, from a holder of the session key.
  FakeServer fake;
  const ClientOptions o = fake.client_options();
  Client client(o);
  ASSERT_TRUE(fake.heard_hello());
  fake.send(proto::MessageType::hello, FakeServer::answer(o.parameters));
  const std::size_t client_before = resident_bytes(::getpid());
  std::mt19937_64 rng(23);
  std::vector<std::uint8_t> bytes(1200, 0x5a), chunk;
  for (int i = 0; i < 40000; ++i) {
    proto::SnapshotChunk c;
    c.snapshot_id = rng();
    c.total_size = static_cast<std::uint32_t>(rng() % (64u << 20)) + 1;
    c.count = static_cast<std::uint16_t>(rng() % 65535 + 1);
    c.index = static_cast<std::uint16_t>(rng() % c.count);
    c.bytes = std::span(bytes).first(std::min<std::size_t>(bytes.size(), c.total_size));
    proto::encode_snapshot_chunk(c, chunk);
    fake.send(proto::MessageType::snapshot_chunk, chunk);
    if (i % 200 == 199) std::this_thread::sleep_for(1ms);
  }
  ASSERT_TRUE(testing::eventually(30s, [&] { return client.stats().datagrams_received >= 20000; }));
  const std::size_t client_after = resident_bytes(::getpid());
  std::printf("client: %llu chunks of the wrong size, resident %zu -> %zu KiB\n",
              static_cast<unsigned long long>(client.stats().chunks_wrong_size), client_before >> 10,
              client_after >> 10);
  EXPECT_LT(client_after, client_before + (std::size_t{8} << 20));
  EXPECT_EQ(client.stats().snapshots_applied, 0u);
}

// Per-source token buckets (--rate-limit): a source beyond its rate is
// dropped before its datagrams are even decoded, and counted; another
// source (a robot) is served meanwhile.
TEST(ClientServerRobustness, ASourceBeyondItsRateIsDroppedFirst) {
  ServerProcess server({"--think-threads", "1", "--rate-limit", "50"});
  namespace asio = boost::asio;
  asio::io_context io;
  asio::ip::udp::socket attacker(io, asio::ip::udp::endpoint(asio::ip::udp::v4(), 0));
  const asio::ip::udp::endpoint to(asio::ip::make_address("127.0.0.1"), server.udp());
  std::vector<std::uint8_t> payload(100, 0x33), d;
  const auto start = std::chrono::steady_clock::now();
  for (std::uint64_t i = 0; i < 1000; ++i) {
    proto::encode_message(proto::MessageType::heartbeat, 1, 77, i, payload, d);
    attacker.send_to(asio::buffer(d), to);
    if (i % 100 == 99) std::this_thread::sleep_for(1ms);  // within the socket's buffer
  }
  nlohmann::json status;
  ASSERT_TRUE(testing::eventually(30s, [&] {
    status = status_of(server);
    return status["datagrams_received"] == 1000;
  })) << status.dump();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::uint64_t limited = status["datagrams_rejected"]["rate_limited"];
  const std::uint64_t passed = status["datagrams_rejected"]["unauthenticated"];
  EXPECT_EQ(limited + passed, 1000u);
  EXPECT_LE(passed, static_cast<std::uint64_t>(50 + 50 * seconds) + 1);  // the burst, then 50 a second
  EXPECT_GE(passed, 50u);
  Client robot(small_client(server.url(), 95));
  EXPECT_TRUE(robot.wait_for_server(std::chrono::seconds(30)));
}

// HTTP against slow clients: 500 connections from one address (127.0.0.2) that send half a
// request and wait. The server keeps 8 of them and closes the others on arrival; a connection
// that has not sent a whole request within its second is closed; /status from another address
// (127.0.0.1) is answered every time meanwhile.
TEST(ClientServerRobustness, SlowHttpClientsFromOneAddressCannotHoldStatus) {
  ServerProcess server({"--think-threads", "1"});
  namespace asio = boost::asio;
  asio::io_context io;
  const asio::ip::tcp::endpoint to(asio::ip::make_address("127.0.0.1"), server.http());
  const std::string half = "GET /status HTTP/1.1\r\nHost: 127.0.0.1\r\n";
  std::vector<std::unique_ptr<asio::ip::tcp::socket>> slow;
  for (int i = 0; i < 500; ++i) {
    auto s = std::make_unique<asio::ip::tcp::socket>(io);
    boost::system::error_code ec;
    s->open(asio::ip::tcp::v4(), ec);
    if (!ec) s->bind({asio::ip::make_address("127.0.0.2"), 0}, ec);
    if (!ec) s->connect(to, ec);
    if (!ec) asio::write(*s, asio::buffer(half), ec);
    ASSERT_FALSE(ec && i == 0) << "cannot connect from 127.0.0.2: " << ec.message();
    slow.push_back(std::move(s));
  }
  for (int i = 0; i < 3; ++i) {
    const std::string body = testing::http_get(server.http(), "/status");
    ASSERT_FALSE(body.empty()) << "status " << i << " of 3 went unanswered";
    EXPECT_EQ(nlohmann::json::parse(body)["authentication"], "keyed");
  }
  EXPECT_GE(status_of(server)["http_connections_refused"].get<std::uint64_t>(), 492u);
  // Every slow connection ends: closed on arrival, or at its deadline without an answer.
  std::size_t answered = 0;
  for (auto& s : slow) {
    s->non_blocking(true);
    ASSERT_TRUE(testing::eventually(30s, [&] {
      char byte = 0;
      boost::system::error_code ec;
      const std::size_t n = s->read_some(asio::buffer(&byte, 1), ec);
      if (n > 0) ++answered;
      return ec && ec != asio::error::would_block;
    }));
  }
  EXPECT_EQ(answered, 0u) << "half a request got an answer";
}

}  // namespace
}  // namespace wirefit
