// What a robot that holds a key cannot do to another robot (PROTOCOL.md §8): with its own
// session's key (the default, per-robot keys), anything of another session; with the key of the
// victim's session (robots that share one), move the victim's replay windows with COOKIEs or
// datagrams under the session key, take its sender id, or make the server give up its numbers;
// and what an observer without the key cannot read. Real
// processes and raw sockets on 127.0.0.1; a fake server where the attack is on the robot's side.
#include <cstring>

#include "client_server.hpp"
#include "wirefit/proto/snapshot_assembler.hpp"

namespace wirefit {
namespace {

using namespace client_server;
namespace asio = boost::asio;

// A client HELLO for a boat-shaped learner with `o`'s parameters.
proto::Hello client_hello(const ClientOptions& o) {
  proto::Hello h;
  h.state_size = 7;
  h.action_size = 2;
  h.parameters = o.parameters;
  return h;
}

// Every datagram waiting on `socket` (non-blocking), decoded; those of `type` (any, without one)
// are kept, as bytes.
std::vector<std::vector<std::uint8_t>> drain(asio::ip::udp::socket& socket, std::optional<proto::MessageType> type) {
  std::vector<std::vector<std::uint8_t>> kept;
  socket.non_blocking(true);
  std::array<std::uint8_t, 65536> buffer{};
  while (true) {
    boost::system::error_code ec;
    asio::ip::udp::endpoint from;
    const std::size_t n = socket.receive_from(asio::buffer(buffer), from, 0, ec);
    if (ec) break;
    proto::DatagramView d;
    if (proto::decode_datagram(std::span(buffer.data(), n), d) == proto::DecodeError::ok &&
        (!type || d.header.type == *type)) {
      kept.emplace_back(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(n));
    }
  }
  socket.non_blocking(false);
  return kept;
}

// PROTOCOL.md §8, sender ids: a key holder that asks for a live robot's id from its own address
// is refused (sender_in_use) and keeps no entry, so its HEARTBEAT (durable 2^63: "give up
// everything below") and its experiences under that id are not admitted. The robot stores on,
// nothing of it is called missing, and its acknowledged experiences are all on the server.
TEST(ClientServerKeyHolder, ALiveRobotsSenderIdIsNotTakenFromAnotherAddress) {
  ServerProcess server({"--think-threads", "1"});
  ClientOptions o = boat_sized(server.url(), 90);
  o.client_id = 777;
  Client robot(o);
  testing::ActLoop loop(robot, 2ms);
  ASSERT_TRUE(testing::eventually(30s, [&] { return session_of(status_of(server), 90)["experiences"] > 100; }));

  asio::io_context io;
  asio::ip::udp::socket attacker(io, asio::ip::udp::endpoint(asio::ip::udp::v4(), 0));
  const asio::ip::udp::endpoint to(asio::ip::make_address("127.0.0.1"), server.udp());
  // Above every number the robot used, so that it is no replay of the robot's HELLOs.
  std::uint64_t sequence = std::uint64_t{1} << 63;
  ASSERT_FALSE(hello_with_cookie(attacker, to, 90, 777, client_hello(o), sequence).empty());
  ASSERT_TRUE(testing::eventually(30s, [&] {
    return status_of(server)["datagrams_rejected"]["sender_in_use"].get<std::uint64_t>() >= 1;
  })) << status_of(server).dump();
  std::vector<std::uint8_t> payload, datagram;
  proto::encode_heartbeat({1, ~std::uint64_t{0} >> 1, 0, ~std::uint64_t{0} >> 1}, payload);
  proto::encode_message(proto::MessageType::heartbeat, 90, 777, sequence++, payload, datagram, &testing::robot_key(90));
  attacker.send_to(asio::buffer(datagram), to);
  proto::ExperienceBatchWriter w;
  w.begin(payload, 7, 2, std::uint64_t{1} << 40);
  const std::vector<double> s(7, 0.1), a(2, 0.2);
  for (int i = 0; i < 10; ++i) w.add({s, a, s, -0.5});
  proto::encode_message(proto::MessageType::experience_batch, 90, 777, sequence++, payload, datagram,
                        &testing::robot_key(90));
  attacker.send_to(asio::buffer(datagram), to);
  ASSERT_TRUE(testing::eventually(30s, [&] {
    return status_of(server)["datagrams_rejected"]["not_admitted"].get<std::uint64_t>() >= 2;
  })) << status_of(server).dump();
  const std::uint64_t before = session_of(status_of(server), 90)["experiences"];
  ASSERT_TRUE(testing::eventually(30s, [&] { return session_of(status_of(server), 90)["experiences"] > before + 100; }));
  loop.stop();
  // Everything the robot sent is acknowledged as durable, and on the server.
  ASSERT_TRUE(testing::eventually(30s, [&] {
    const ClientStats st = robot.stats();
    return st.durable_acknowledged == st.experiences_sent && st.unacknowledged == 0;
  }));
  const nlohmann::json session = session_of(status_of(server), 90);
  EXPECT_EQ(session["missing"], 0);
  EXPECT_EQ(session["clients"], 1);
  EXPECT_EQ(session["experiences"], robot.stats().experiences_sent);
  EXPECT_EQ(drain(attacker, proto::MessageType::snapshot_chunk).size(), 0u);  // nothing of the session's weights
}

// PROTOCOL.md §8, per-robot keys (the default): a robot of session 93 holds only its session's
// key, so everything it sends for any other session fails the tag before anything is read: the
// squat (a HELLO for the victim's session 94, and for a session nobody has opened), the fill (a
// HELLO for each of 80 sessions, more than the server's 64), the sender-id hijack (a HEARTBEAT
// "durable 2^63" and a batch under the victim's id) and a COOKIE-style jam of the victim's
// window. The server opens no session and admits no client for it, before and after a restart
// from its data directory, and the victim's robot stores on with every acknowledged experience on
// the server.
TEST(ClientServerKeyHolder, AnotherRobotsKeyOpensNoSessionAndMovesNothingOfTheVictim) {
  const std::string data = testing::temp_dir("own-keys");
  const std::vector<std::string> args{"--think-threads", "1", "--data-dir", data};
  auto server = std::make_unique<ServerProcess>(args);
  const std::uint16_t port = server->udp();
  ClientOptions o = boat_sized(server->url(), 94);
  o.client_id = 4242;
  Client victim(o);
  testing::ActLoop loop(victim, 2ms);
  ASSERT_TRUE(testing::eventually(30s, [&] { return session_of(status_of(*server), 94)["experiences"] > 100; }));

  asio::io_context io;
  asio::ip::udp::socket attacker(io, asio::ip::udp::endpoint(asio::ip::udp::v4(), 0));
  const proto::Key& own = testing::robot_key(93);  // the attacker's: its own session's key
  std::uint64_t sequence = std::uint64_t{1} << 63;
  const auto attack = [&](const asio::ip::udp::endpoint& to) {
    std::vector<std::uint8_t> payload, datagram;
    proto::encode_hello(client_hello(o), payload);
    const auto send = [&](proto::MessageType type, std::uint32_t session, std::uint32_t sender) {
      proto::encode_message(type, session, sender, sequence++, payload, datagram, &own);
      attacker.send_to(asio::buffer(datagram), to);
    };
    send(proto::MessageType::hello, 94, 5000);  // squat the victim's session
    for (std::uint32_t session = 1000; session < 1080; ++session) send(proto::MessageType::hello, session, 5001);
    proto::encode_heartbeat({1, ~std::uint64_t{0} >> 1, 0, ~std::uint64_t{0} >> 1}, payload);
    send(proto::MessageType::heartbeat, 94, 4242);
    proto::ExperienceBatchWriter w;
    w.begin(payload, 7, 2, std::uint64_t{1} << 40);
    const std::vector<double> x(7, 0.1), u(2, 0.2);
    for (int i = 0; i < 10; ++i) w.add({x, u, x, -0.5});
    send(proto::MessageType::experience_batch, 94, 4242);
    return 1 + 80 + 2;
  };
  const auto rejected_bad_tag = [&] {
    return status_of(*server)["datagrams_rejected"]["bad_tag"].get<std::uint64_t>();
  };
  const auto settled = [&](std::uint64_t expected_bad_tags) {
    ASSERT_TRUE(testing::eventually(30s, [&] { return rejected_bad_tag() >= expected_bad_tags; }))
        << status_of(*server).dump();
    const nlohmann::json status = status_of(*server);
    ASSERT_EQ(status["sessions"].size(), 1u) << status.dump();  // the victim's only
    EXPECT_EQ(session_of(status, 94)["clients"], 1);
    // Every one of the attacker's datagrams, and nothing of the victim's, failed the tag.
    EXPECT_EQ(status["datagrams_rejected"]["bad_tag"], expected_bad_tags);
    EXPECT_EQ(status["datagrams_rejected"]["sender_in_use"], 0);
    EXPECT_EQ(drain(attacker, std::nullopt).size(), 0u) << "not a byte back";
  };
  const std::uint64_t sent = static_cast<std::uint64_t>(attack({asio::ip::make_address("127.0.0.1"), port}));
  settled(sent);
  std::uint64_t before = session_of(status_of(*server), 94)["experiences"];
  ASSERT_TRUE(testing::eventually(30s, [&] { return session_of(status_of(*server), 94)["experiences"] > before + 100; }));

  // After a restart from the data directory: the victim's session alone comes back, and the
  // attack fails as before.
  server.reset();
  server = std::make_unique<ServerProcess>(args, port);
  ASSERT_TRUE(testing::eventually(30s, [&] {  // restored, and the victim admitted again
    const nlohmann::json session = session_of(status_of(*server), 94);
    return !session.is_null() && session["clients"] == 1;
  }));
  attack({asio::ip::make_address("127.0.0.1"), port});
  settled(sent);
  before = session_of(status_of(*server), 94)["experiences"];
  ASSERT_TRUE(testing::eventually(30s, [&] { return session_of(status_of(*server), 94)["experiences"] > before + 100; }));
  loop.stop();
  ASSERT_TRUE(testing::eventually(30s, [&] {
    const ClientStats st = victim.stats();
    return st.durable_acknowledged == st.experiences_sent && st.unacknowledged == 0;
  }));
  EXPECT_EQ(session_of(status_of(*server), 94)["missing"], 0);
}

// PROTOCOL.md §8, the pair's keys both ways: a client paired with a signing server tags its
// batches with its transmit key. Once the server has taken one, a batch of that client's sender
// id and address under the session key (what a key holder that forges the source sends) is
// refused before it moves anything, even with sequence number 2^64-2, and the client's next
// batch is stored. The client here is raw, so the test shows every byte of the exchange.
TEST(ClientServerKeyHolder, APairedClientsWindowMovesOnlyUnderItsPairKey) {
  const proto::Key seed = proto::random_key();
  const std::string seed_path = signing_seed_file("pair", seed);
  ASSERT_FALSE(seed_path.empty());
  ServerProcess server({"--think-threads", "1", "--signing-key", seed_path});
  std::filesystem::remove(seed_path);
  const proto::Key server_public = proto::signing_key_from_seed(seed).public_key;

  asio::io_context io;
  asio::ip::udp::socket socket(io, asio::ip::udp::endpoint(asio::ip::udp::v4(), 0));
  const asio::ip::udp::endpoint to(asio::ip::make_address("127.0.0.1"), server.udp());
  const ClientOptions o = boat_sized(server.url(), 91);
  const proto::ExchangeKey exchange = proto::random_exchange_key();
  proto::Hello hello = client_hello(o);
  hello.exchange_key = exchange.public_key;
  hello.challenge = proto::random_challenge();
  const std::uint32_t id = 4242;
  std::uint64_t sequence = proto::random_sequence_start();
  ASSERT_FALSE(hello_with_cookie(socket, to, 91, id, hello, sequence).empty());
  // The server's answer, signed for this client over its challenge.
  std::optional<proto::PairKeys> pair;
  ASSERT_TRUE(testing::eventually(30s, [&] {
    std::vector<std::uint8_t> plain(proto::kMaxDatagram);
    for (const auto& bytes : drain(socket, proto::MessageType::hello)) {
      proto::DatagramView d;
      proto::Hello answer;
      if (proto::decode_datagram(bytes, d) != proto::DecodeError::ok ||
          proto::unseal(d, &testing::robot_key(91), plain) != proto::DecodeError::ok ||
          proto::decode_hello(d.payload, answer) != proto::DecodeError::ok || answer.challenge != hello.challenge ||
          !proto::hello_signature_valid(91, d.header.sender, id, d.payload.first(proto::kHelloSignedSize),
                                        answer.signature, server_public)) {
        continue;
      }
      pair = proto::client_pair_keys(exchange, answer.exchange_key);
    }
    return pair.has_value();
  }));

  std::uint64_t number = 0;
  auto batch = [&](std::uint64_t seq, const proto::Key& key) {
    std::vector<std::uint8_t> payload, datagram;
    proto::ExperienceBatchWriter w;
    w.begin(payload, 7, 2, number);
    const std::vector<double> s(7, 0.1), a(2, 0.2);
    for (int i = 0; i < 10; ++i) w.add({s, a, s, -0.5});
    number += 10;
    proto::encode_message(proto::MessageType::experience_batch, 91, id, seq, payload, datagram, &key);
    socket.send_to(asio::buffer(datagram), to);
  };
  const auto experiences = [&] { return session_of(status_of(server), 91)["experiences"].get<std::uint64_t>(); };
  const auto rejected = [&](const char* reason) {
    return status_of(server)["datagrams_rejected"][reason].get<std::uint64_t>();
  };
  batch(sequence++, pair->transmit);
  ASSERT_TRUE(testing::eventually(30s, [&] { return experiences() == 10; }));
  // The forged source: this client's id and address, the session's key, a window-jamming number.
  const std::uint64_t bad_tags = rejected("bad_tag");
  batch(~std::uint64_t{0} - 1, testing::robot_key(91));
  ASSERT_TRUE(testing::eventually(30s, [&] { return rejected("bad_tag") == bad_tags + 1; }));
  batch(sequence++, pair->transmit);
  ASSERT_TRUE(testing::eventually(30s, [&] { return experiences() == 20; }));
  // Under the pair's key, a number taken is still a replay.
  const std::uint64_t replays = rejected("replayed");
  batch(sequence - 1, pair->transmit);
  ASSERT_TRUE(testing::eventually(30s, [&] { return rejected("replayed") == replays + 1; }));
  EXPECT_EQ(experiences(), 20u);
}

// PROTOCOL.md §8, COOKIEs at a pinned robot: a COOKIE is under the session's key, so it moves no
// window. A key holder's COOKIE that answers none of the robot's HELLOs is refused as a replay;
// one that echoes the robot's challenge (seen on the wire) with sequence 2^64-2 as the server's
// sender id is taken as a cookie and nothing more: the server's next snapshot is applied. A flood
// of such COOKIEs makes the robot send at most one HELLO a quarter of its HELLO interval.
TEST(ClientServerKeyHolder, ACookieMovesNoWindowAndCannotMakeARobotFlood) {
  const proto::SigningKey server_key = proto::signing_key_from_seed(proto::random_key());
  FakeServer fake;
  ClientOptions o = fake.client_options();
  o.server_public_key = server_key.public_key;
  o.unpinned = false;
  o.hello_interval = std::chrono::milliseconds(200);
  Client robot(o);
  ASSERT_TRUE(fake.heard_hello());
  const auto rejected = [&](proto::DecodeError e) {
    return robot.stats().received_rejected[static_cast<std::size_t>(e)];
  };
  // The server proves itself and pairs; its first snapshot is applied.
  const proto::ExchangeKey exchange = proto::random_exchange_key();
  proto::Hello answer = FakeServer::answer_hello(o.parameters);
  answer.exchange_key = exchange.public_key;
  answer.challenge = fake.hello().challenge;
  std::vector<std::uint8_t> payload;
  proto::encode_hello(answer, payload);
  const proto::Signature signature =
      proto::sign_hello(3, 42, fake.client_id(), std::span(payload).first(proto::kHelloSignedSize), server_key);
  std::copy(signature.begin(), signature.end(), payload.begin() + proto::kHelloSignedSize);
  fake.send(proto::MessageType::hello, payload);
  const std::optional<proto::PairKeys> pair = proto::server_pair_keys(exchange, fake.hello().exchange_key);
  ASSERT_TRUE(pair.has_value());
  auto send_snapshot = [&](std::uint64_t id) {
    LearnerParameters p = o.parameters;
    p.seed = id;
    Snapshot s = Learner(7, 2, p).snapshot();
    s.twin_weights.clear();
    s.snapshot_id = id;
    std::vector<std::uint8_t> bytes = encode_snapshot(s);
    const proto::Signature sig = proto::sign_snapshot(3, id, bytes, server_key);
    bytes.insert(bytes.end(), sig.begin(), sig.end());
    for (const auto& chunk : proto::split_snapshot(bytes, id, 1000)) {
      std::vector<std::uint8_t> chunk_payload;
      proto::encode_snapshot_chunk(chunk, chunk_payload);
      fake.send(proto::MessageType::snapshot_chunk, chunk_payload, 42, &pair->transmit);
    }
  };
  send_snapshot(5);
  ASSERT_TRUE(testing::eventually(10s, [&] { return robot.stats().snapshots_applied == 1; }));
  // The robot's batches to its verified server are under the pair's key now.
  std::vector<std::uint8_t> datagram;
  auto cookie = [&](const proto::Challenge& challenge, std::uint64_t sequence, std::uint8_t fill) {
    proto::CookieAnswer c;
    c.cookie.fill(fill);
    c.challenge = challenge;
    std::vector<std::uint8_t> p;
    proto::encode_cookie(c, p);
    proto::encode_message(proto::MessageType::cookie, 3, 42, sequence, p, datagram, &testing::robot_key(3));
    fake.send(datagram);
  };
  const std::uint64_t replayed = rejected(proto::DecodeError::replayed);
  cookie(proto::random_challenge(), ~std::uint64_t{0} - 1, 0x11);
  ASSERT_TRUE(testing::eventually(10s, [&] { return rejected(proto::DecodeError::replayed) == replayed + 1; }));
  const std::uint64_t cookies = robot.stats().cookies_received;
  cookie(fake.hello().challenge, ~std::uint64_t{0} - 1, 0x22);
  ASSERT_TRUE(testing::eventually(10s, [&] { return robot.stats().cookies_received == cookies + 1; }));
  send_snapshot(6);
  ASSERT_TRUE(testing::eventually(10s, [&] { return robot.stats().snapshots_applied == 2; }))
      << robot.stats().received_rejected[static_cast<std::size_t>(proto::DecodeError::replayed)];
  EXPECT_EQ(robot.snapshot().snapshot_id, 6u);

  // A flood: 2,000 COOKIEs, each a new cookie echoing the challenge, as fast as the socket takes them.
  fake.drain_hellos();
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 2000; ++i) cookie(fake.hello().challenge, 1000 + static_cast<std::uint64_t>(i), static_cast<std::uint8_t>(i));
  ASSERT_TRUE(testing::eventually(10s, [&] { return robot.stats().cookies_received >= cookies + 1 + 2000; }));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() + 0.2;
  const std::size_t hellos = fake.drain_hellos();
  // At most one at once per 50 ms, plus the HELLO rounds (every 200 ms), over the flood and its tail.
  EXPECT_LE(static_cast<double>(hellos), seconds / 0.05 + seconds / 0.2 + 2) << hellos << " HELLOs in " << seconds << " s";
}

}  // namespace
}  // namespace wirefit

namespace wirefit {
namespace {

using namespace client_server;
namespace asio = boost::asio;

// Whether `needle` occurs in `hay`.
bool contains(std::span<const std::uint8_t> hay, std::span<const std::uint8_t> needle) {
  return std::search(hay.begin(), hay.end(), needle.begin(), needle.end()) != hay.end();
}

// PROTOCOL.md §8, privacy: what a passive observer of the wire (or of the DDS bus, which carries
// the same datagrams) sees without the key. A robot's experiences, whose states hold a value
// chosen to be found, and a server's HELLO answer and snapshot, which begins `WFNNSNAP`, appear
// in no datagram; with the key every one of them opens, and there they are.
TEST(ClientServerKeyHolder, APassiveObserverWithoutTheKeyReadsNoExperienceAndNoSnapshot) {
  ServerProcess server({"--think-threads", "1", "--publish-ms", "20"});
  asio::io_context io;
  asio::ip::udp::socket socket(io, asio::ip::udp::endpoint(asio::ip::udp::v4(), 0));
  const asio::ip::udp::endpoint to(asio::ip::make_address("127.0.0.1"), server.udp());
  const ClientOptions o = boat_sized(server.url(), 92);
  std::uint64_t sequence = proto::random_sequence_start();
  ASSERT_FALSE(hello_with_cookie(socket, to, 92, 5151, client_hello(o), sequence).empty());
  // Admitted once the server answers (the session is made on its own thread).
  std::vector<std::vector<std::uint8_t>> seen;
  ASSERT_TRUE(testing::eventually(30s, [&] {
    for (auto& bytes : drain(socket, proto::MessageType::hello)) seen.push_back(std::move(bytes));
    return !seen.empty();
  }));
  // Experiences with a state component of 0.123456789 (its eight bytes, little-endian, as a batch holds it).
  const double marker = 0.123456789;
  std::array<std::uint8_t, 8> marker_bytes{};
  {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &marker, 8);
    for (int i = 0; i < 8; ++i) marker_bytes[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(bits >> (8 * i));
  }
  std::vector<std::uint8_t> payload, datagram;
  proto::ExperienceBatchWriter w;
  w.begin(payload, 7, 2, 0);
  const std::vector<double> s{marker, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6}, a(2, 0.2);
  for (int i = 0; i < 10; ++i) w.add({s, a, s, -0.5});
  ASSERT_TRUE(contains(payload, marker_bytes)) << "the plaintext batch holds the marker";
  proto::encode_message(proto::MessageType::experience_batch, 92, 5151, sequence++, payload, datagram,
                        &testing::robot_key(92));
  EXPECT_FALSE(contains(datagram, marker_bytes)) << "an experience in the clear";
  socket.send_to(asio::buffer(datagram), to);
  ASSERT_TRUE(testing::eventually(30s, [&] { return session_of(status_of(server), 92)["experiences"] == 10; }));

  // What the server sends this client: its HELLO answers and a snapshot in chunks.
  proto::SnapshotAssembler assembler;
  std::vector<std::uint8_t> plain(proto::kMaxDatagram);
  bool answered = false;
  for (const auto& bytes : seen) {
    proto::DatagramView d;
    proto::Hello answer;
    answered = answered || (proto::decode_datagram(bytes, d) == proto::DecodeError::ok &&
                            proto::unseal(d, &testing::robot_key(92), plain) == proto::DecodeError::ok &&
                            proto::decode_hello(d.payload, answer) == proto::DecodeError::ok);
  }
  const std::string magic = "WFNNSNAP";
  const std::span<const std::uint8_t> magic_bytes(reinterpret_cast<const std::uint8_t*>(magic.data()), magic.size());
  ASSERT_TRUE(testing::eventually(30s, [&] {
    for (auto& bytes : drain(socket, std::nullopt)) {
      seen.push_back(bytes);
      proto::DatagramView d;
      if (proto::decode_datagram(seen.back(), d) != proto::DecodeError::ok) continue;
      EXPECT_EQ(proto::unseal(d, &testing::robot_key(92), plain), proto::DecodeError::ok);
      if (d.header.type == proto::MessageType::hello) {
        proto::Hello answer;
        answered = answered || proto::decode_hello(d.payload, answer) == proto::DecodeError::ok;
        continue;
      }
      proto::SnapshotChunk chunk;
      if (d.header.type == proto::MessageType::snapshot_chunk &&
          proto::decode_snapshot_chunk(d.payload, chunk) == proto::DecodeError::ok &&
          assembler.add(chunk) == proto::SnapshotAssembler::Result::complete) {
        EXPECT_TRUE(contains(assembler.bytes(), magic_bytes)) << "the opened snapshot begins with its magic";
        return answered;
      }
    }
    return false;
  }));
  for (const auto& bytes : seen) {
    EXPECT_FALSE(contains(bytes, magic_bytes)) << "a snapshot in the clear";
    proto::DatagramView d;
    ASSERT_EQ(proto::decode_datagram(bytes, d), proto::DecodeError::ok);
    EXPECT_TRUE(d.authenticated());
    EXPECT_NE(proto::unseal(d, nullptr, plain), proto::DecodeError::ok) << "an observer without the key opens nothing";
  }
}

}  // namespace
}  // namespace wirefit
