// Security of the client/server form (PROTOCOL.md §8): keys, replays, spoofed and signed
// snapshots, pinned clients and restarts, a key holder posing as a server, insecure mode.
// Real processes on 127.0.0.1.
#include "client_server.hpp"

namespace wirefit {
namespace {

using namespace client_server;

// PROTOCOL.md §8, against an attacker on the network who has no key: its
// HELLOs, experiences and heartbeats (untagged, or tagged with another key)
// create nothing and get no reply of any size, so they cannot fill the
// session table and the amplification before authentication is 0. A keyed
// datagram sent again (from its own address or another) is a replay, taken
// once and answered once.
TEST(ClientServerSecurity, WithoutTheKeyNothingIsCreatedOrAnswered) {
  ServerProcess server({"--think-threads", "1", "--max-sessions", "4"});
  namespace asio = boost::asio;
  asio::io_context io;
  asio::ip::udp::socket attacker(io, asio::ip::udp::endpoint(asio::ip::udp::v4(), 0)),
      elsewhere(io, asio::ip::udp::endpoint(asio::ip::udp::v4(), 0));
  const asio::ip::udp::endpoint to(asio::ip::make_address("127.0.0.1"), server.udp());
  const proto::Key wrong = proto::random_key();
  std::uint64_t sequence = 0;
  auto datagram = [&](proto::MessageType type, std::uint32_t session, const std::vector<std::uint8_t>& payload,
                      const proto::Key* key) {
    std::vector<std::uint8_t> d;
    proto::encode_message(type, session, 900, sequence++, payload, d, key);
    return d;
  };
  proto::Hello hello;
  hello.state_size = 3;
  hello.action_size = 1;
  std::vector<std::uint8_t> hello_payload, batch, heartbeat;
  proto::encode_hello(hello, hello_payload);
  proto::ExperienceBatchWriter w;
  w.begin(batch, 3, 1);
  const std::vector<double> s(3, 0.1), a(1, 0.2);
  for (int i = 0; i < 10; ++i) w.add({s, a, s, -0.5});
  proto::encode_heartbeat({1, 10, 0, 0}, heartbeat);
  // 100 sessions' HELLOs and their experiences and heartbeats, half untagged, half under another key.
  for (std::uint32_t session = 1; session <= 100; ++session) {
    const proto::Key* key = session % 2 == 0 ? &wrong : nullptr;
    for (const auto& [type, payload] : {std::pair{proto::MessageType::hello, &hello_payload},
                                        std::pair{proto::MessageType::experience_batch, &batch},
                                        std::pair{proto::MessageType::heartbeat, &heartbeat}}) {
      attacker.send_to(asio::buffer(datagram(type, session, *payload, key)), to);
    }
  }
  nlohmann::json status;
  ASSERT_TRUE(testing::eventually(30s, [&] {
    status = status_of(server);
    return status["datagrams_rejected"]["unauthenticated"] == 150 && status["datagrams_rejected"]["bad_tag"] == 150;
  })) << status.dump();
  EXPECT_EQ(status["sessions"].size(), 0u);
  EXPECT_EQ(status["authentication"], "keyed");
  EXPECT_EQ(attacker.available(), 0u);  // not a byte back
  // A keyed robot still gets a session: the table was not touched.
  Client robot(small_client(server.url(), 60));
  ASSERT_TRUE(robot.wait_for_server(std::chrono::seconds(30)));
  // Replays of keyed datagrams: taken and answered once, from wherever they come.
  // (A keyed HELLO gets a cookie, 64 bytes against its 287, and only its echo is admitted.)
  const auto keyed_hello = hello_with_cookie(attacker, to, 61, 900, hello, sequence);
  ASSERT_FALSE(keyed_hello.empty());
  const auto keyed_batch = datagram(proto::MessageType::experience_batch, 61, batch, &testing::robot_key(61));
  ASSERT_TRUE(testing::eventually(30s, [&] { return attacker.available() > 0; }));  // its HELLO answer
  attacker.send_to(asio::buffer(keyed_batch), to);
  ASSERT_TRUE(testing::eventually(30s, [&] { return session_of(status_of(server), 61)["experiences"] == 10; }));
  for (int i = 0; i < 3; ++i) {
    attacker.send_to(asio::buffer(keyed_hello), to);
    elsewhere.send_to(asio::buffer(keyed_hello), to);  // a replay with another source address
    attacker.send_to(asio::buffer(keyed_batch), to);
  }
  ASSERT_TRUE(testing::eventually(30s, [&] { return status_of(server)["datagrams_rejected"]["replayed"] == 9; }));
  EXPECT_EQ(session_of(status_of(server), 61)["experiences"], 10);
  EXPECT_EQ(session_of(status_of(server), 61)["clients"], 1);
  EXPECT_EQ(elsewhere.available(), 0u);
  // A fresh keyed HELLO that names `elsewhere` (as a spoofed source would): a cookie back, no larger
  // than the HELLO, and no session until its echo.
  const auto fresh = datagram(proto::MessageType::hello, 62, hello_payload, &testing::robot_key(62));
  elsewhere.send_to(asio::buffer(fresh), to);
  ASSERT_TRUE(testing::eventually(30s, [&] { return elsewhere.available() > 0; }));
  std::array<std::uint8_t, 65536> reply{};
  asio::ip::udp::endpoint from;
  const std::size_t n = elsewhere.receive_from(asio::buffer(reply), from);
  EXPECT_EQ(n, proto::kOverhead + proto::kTagSize + proto::kCookiePayloadSize);
  EXPECT_LE(n, fresh.size());  // amplification at most 1
  EXPECT_TRUE(session_of(status_of(server), 62).is_null());
  EXPECT_GE(status_of(server)["cookies_sent"].get<std::uint64_t>(), 2u);
}

// Keys per session (--session-key, no --key): a robot holding one
// session's key cannot create, squat or feed another session, nor any
// session the server does not list; the keyed robot of each session is served.
TEST(ClientServerSecurity, ASessionKeyOpensThatSessionOnly) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("wirefit-keys-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const proto::Key five = proto::random_key(), six = proto::random_key();
  ASSERT_EQ(proto::write_key_file((dir / "5.key").string(), five), "");
  ASSERT_EQ(proto::write_key_file((dir / "6.key").string(), six), "");
  ServerProcess server({"--think-threads", "1", "--session-key", "5:" + (dir / "5.key").string(), "--session-key",
                        "6:" + (dir / "6.key").string()});
  fs::remove_all(dir);
  auto robot = [&](std::uint32_t session, const proto::Key& key) {
    ClientOptions o = small_client(server.url(), session);
    o.key = key;
    return std::make_unique<Client>(o);
  };
  // The robot of session 6 squats session 5, and asks for an unlisted session 7.
  auto squatter = robot(5, six);
  auto stranger = robot(7, six);
  ASSERT_TRUE(testing::eventually(30s, [&] {
    return status_of(server)["datagrams_rejected"]["bad_tag"].get<std::uint64_t>() >= 4;
  }));
  EXPECT_EQ(status_of(server)["sessions"].size(), 0u);
  EXPECT_EQ(squatter->stats().snapshots_applied, 0u);
  auto five_robot = robot(5, five);
  auto six_robot = robot(6, six);
  ASSERT_TRUE(five_robot->wait_for_server(std::chrono::seconds(30)));
  ASSERT_TRUE(six_robot->wait_for_server(std::chrono::seconds(30)));
  const auto status = status_of(server);
  EXPECT_EQ(status["sessions"].size(), 2u);
  EXPECT_EQ(session_of(status, 5)["clients"], 1);
  EXPECT_EQ(session_of(status, 6)["clients"], 1);
  EXPECT_TRUE(session_of(status, 7).is_null());
  EXPECT_FALSE(squatter->wait_for_server(std::chrono::milliseconds(300)));
}

// --shared-key, the lab's choice: one key is every session's, as it is; robots holding it are
// served in any session, and a robot holding a key derived from it (one for the default, --key)
// is not.
TEST(ClientServerSecurity, ASharedKeyIsEverySessionsKeyAsItIs) {
  ServerProcess server({"--think-threads", "1", "--shared-key", testing::test_key_file()});
  auto robot = [&](std::uint32_t session, const proto::Key& key) {
    ClientOptions o = small_client(server.url(), session);
    o.key = key;
    return std::make_unique<Client>(o);
  };
  auto eight = robot(8, testing::test_key());
  auto nine = robot(9, testing::test_key());
  ASSERT_TRUE(eight->wait_for_server(std::chrono::seconds(30)));
  ASSERT_TRUE(nine->wait_for_server(std::chrono::seconds(30)));
  auto derived = robot(10, testing::robot_key(10));
  ASSERT_TRUE(testing::eventually(30s, [&] {
    return status_of(server)["datagrams_rejected"]["bad_tag"].get<std::uint64_t>() >= 1;
  }));
  EXPECT_FALSE(derived->wait_for_server(std::chrono::milliseconds(300)));
  const auto status = status_of(server);
  EXPECT_EQ(status["sessions"].size(), 2u);
  EXPECT_TRUE(session_of(status, 10).is_null());
}

// PROTOCOL.md §8, at the client: snapshots with no tag, another key's tag,
// or sent again are never applied and are counted; so are datagrams of a
// server instance the client has seen replaced (an old sender id replayed).
TEST(ClientServerSecurity, ASpoofedOrReplayedSnapshotIsNeverApplied) {
  FakeServer fake;
  const ClientOptions o = fake.client_options();
  Client client(o);
  ASSERT_TRUE(fake.heard_hello());
  const proto::Key wrong = proto::random_key();
  std::map<std::uint32_t, std::uint64_t> sequences;
  // The datagrams of a snapshot from `sender` under `key`: a HELLO, then its chunks.
  auto snapshot = [&](std::uint32_t sender, std::uint64_t id, const proto::Key* key) {
    std::vector<std::vector<std::uint8_t>> out;
    std::vector<std::uint8_t> payload = FakeServer::answer(o.parameters);
    out.emplace_back();
    proto::encode_message(proto::MessageType::hello, 3, sender, sequences[sender]++, payload, out.back(), key);
    LearnerParameters p = o.parameters;
    p.seed = id;
    Snapshot s = Learner(7, 2, p).snapshot();
    s.twin_weights.clear();  // as a server sends it: a robot acts on the first network only
    s.snapshot_id = id;
    const std::vector<std::uint8_t> bytes = encode_snapshot(s);
    for (const auto& c : proto::split_snapshot(bytes, id, 1000)) {
      proto::encode_snapshot_chunk(c, payload);
      out.emplace_back();
      proto::encode_message(proto::MessageType::snapshot_chunk, 3, sender, sequences[sender]++, payload, out.back(), key);
    }
    return std::pair{out, s.weights};
  };
  auto send_all = [&](const std::vector<std::vector<std::uint8_t>>& datagrams) {
    for (const auto& d : datagrams) fake.send(d);
  };
  const auto [real, real_weights] = snapshot(42, 5, &testing::robot_key(3));
  send_all(real);
  ASSERT_TRUE(testing::eventually(10s, [&] { return client.stats().snapshots_applied == 1; }))
      << "refused " << client.stats().snapshots_refused << ", wrong size " << client.stats().chunks_wrong_size
      << ", ignored " << client.stats().datagrams_ignored << ", replayed "
      << client.stats().received_rejected[static_cast<std::size_t>(proto::DecodeError::replayed)] << ", bad tag "
      << client.stats().received_rejected[static_cast<std::size_t>(proto::DecodeError::bad_tag)];
  EXPECT_EQ(client.snapshot().weights, real_weights);
  const std::size_t datagrams = real.size();
  const auto rejected = [&](proto::DecodeError e) { return client.stats().received_rejected[static_cast<std::size_t>(e)]; };
  // Weight injection: the highest id there is, untagged and under another key.
  send_all(snapshot(42, ~std::uint64_t{0}, nullptr).first);
  send_all(snapshot(42, ~std::uint64_t{0}, &wrong).first);
  send_all(snapshot(77, ~std::uint64_t{0}, &wrong).first);  // posing as a restarted server
  ASSERT_TRUE(testing::eventually(10s, [&] {
    return rejected(proto::DecodeError::unauthenticated) == datagrams &&
           rejected(proto::DecodeError::bad_tag) == 2 * datagrams;
  })) << rejected(proto::DecodeError::unauthenticated) << " " << rejected(proto::DecodeError::bad_tag) << " of "
      << datagrams << "; replayed " << rejected(proto::DecodeError::replayed);
  send_all(real);  // the real server's datagrams again
  ASSERT_TRUE(testing::eventually(10s, [&] { return rejected(proto::DecodeError::replayed) == datagrams; }));
  // The server restarts (a new sender id): its snapshot is applied; the old instance's, replayed, never again.
  const auto [restarted, restarted_weights] = snapshot(43, 1, &testing::robot_key(3));
  send_all(restarted);
  ASSERT_TRUE(testing::eventually(10s, [&] { return client.stats().snapshots_applied == 2; }));
  const auto [old_again, unused] = snapshot(42, 6, &testing::robot_key(3));  // new numbers, a retired sender
  send_all(real);
  send_all(old_again);
  ASSERT_TRUE(testing::eventually(10s, [&] { return rejected(proto::DecodeError::replayed) == 3 * datagrams; }));
  const ClientStats s = client.stats();
  EXPECT_EQ(s.snapshots_applied, 2u);
  EXPECT_EQ(s.server_restarts, 1u);
  EXPECT_EQ(client.snapshot().weights, restarted_weights);
  EXPECT_EQ(client.snapshot().snapshot_id, 1u);
}

// PROTOCOL.md §8: a server with a signing key signs every snapshot; a
// client that pins its public key applies only those, so another holder of
// the session key (a compromised robot, the fake server here) cannot drive
// it. A client pinned to another key applies nothing; one that pins no key
// does not assemble signed snapshots (their size is not its network's).
TEST(ClientServerSecurity, PinnedClientsApplyOnlySnapshotsTheirServerSigned) {
  namespace fs = std::filesystem;
  const proto::Key seed = proto::random_key();
  const std::string seed_file = signing_seed_file("sign", seed);
  ASSERT_FALSE(seed_file.empty());
  const proto::Key server_key = proto::signing_key_from_seed(seed).public_key;
  ServerProcess server({"--think-threads", "1", "--signing-key", seed_file});
  fs::remove(seed_file);
  EXPECT_EQ(status_of(server)["snapshots_signed"], true);
  ClientOptions pinned = boat_sized(server.url(), 80);
  pinned.server_public_key = server_key;
  pinned.unpinned = false;
  ClientOptions wrong = boat_sized(server.url(), 80);
  wrong.server_public_key = proto::signing_key_from_seed(proto::random_key()).public_key;
  wrong.unpinned = false;
  const ClientOptions unpinned = boat_sized(server.url(), 80);
  Client a(pinned), b(wrong), c(unpinned);
  testing::ActLoop loop(a, 2ms);
  ASSERT_TRUE(testing::eventually(30s, [&] {
    return a.stats().snapshots_applied >= 3 && b.stats().hellos_bad_signature >= 3 &&
           c.stats().chunks_wrong_size >= 3;
  })) << a.stats().snapshots_applied << " " << b.stats().hellos_bad_signature << " " << c.stats().chunks_wrong_size;
  loop.stop();
  EXPECT_EQ(a.stats().snapshots_bad_signature, 0u);
  EXPECT_EQ(a.stats().hellos_bad_signature, 0u);
  EXPECT_EQ(b.stats().snapshots_applied, 0u);
  EXPECT_FALSE(b.stats().server_alive);  // it never verified the server, so it never heard from it
  EXPECT_EQ(c.stats().snapshots_applied, 0u);
}

// PROTOCOL.md §8, the restart handshake with a real server: SIGKILL, a
// restart on the same port without a data directory (its snapshot ids start
// again), and the pinned client verifies the new instance, follows it and
// applies its snapshots; nothing was refused on the way.
TEST(ClientServerSecurity, APinnedClientFollowsItsServersRestartThroughTheHandshake) {
  namespace fs = std::filesystem;
  const proto::Key seed = proto::random_key();
  const std::string seed_file = signing_seed_file("sign-r", seed);
  ASSERT_FALSE(seed_file.empty());
  const std::vector<std::string> arguments{"--think-threads", "1", "--signing-key", seed_file, "--publish-ms", "20"};
  auto server = std::make_unique<ServerProcess>(arguments);
  const std::uint16_t port = server->udp();
  ClientOptions o = boat_sized(server->url(), 12);
  o.server_public_key = proto::signing_key_from_seed(seed).public_key;
  o.unpinned = false;
  Client client(o);
  testing::ActLoop loop(client, 5ms);
  ASSERT_TRUE(testing::eventually(30s, [&] { return client.stats().snapshots_applied > 3; }));
  server->child().signal(SIGKILL);
  EXPECT_EQ(server->child().wait(), -SIGKILL);
  server.reset();
  server = std::make_unique<ServerProcess>(arguments, port);
  const std::uint64_t applied = client.stats().snapshots_applied;
  ASSERT_TRUE(testing::eventually(30s, [&] {
    const ClientStats s = client.stats();
    return s.server_restarts == 1 && s.snapshots_applied > applied + 3 && s.server_alive;
  })) << client.stats().server_restarts << " " << client.stats().snapshots_applied;
  loop.stop();
  const ClientStats s = client.stats();
  EXPECT_EQ(s.hellos_bad_signature, 0u);
  EXPECT_EQ(s.snapshots_bad_signature, 0u);
  fs::remove(seed_file);
}

// PROTOCOL.md §8, the restart handshake. Towards a client that pins the
// server's key, a holder of the session key (the fake server here) cannot
// pose as the server or as its restart, replay what the server sent, or
// stall the client with chunks: only an instance that signed its HELLO
// over the client's challenge is followed, and what it sends is tagged
// with the key the two derived. The fake plays the real server too, with
// the signing key, so the test shows both sides of every line.
TEST(ClientServerSecurity, ASessionKeyHolderCannotPoseAsAPinnedClientsServerOrItsRestart) {
  const proto::Key seed = proto::random_key();
  const proto::SigningKey server_key = proto::signing_key_from_seed(seed), other = proto::signing_key_from_seed(proto::random_key());
  FakeServer fake;
  ClientOptions o = fake.client_options();
  o.server_public_key = server_key.public_key;
  o.unpinned = false;
  Client robot(o);
  ASSERT_TRUE(fake.heard_hello());
  EXPECT_NE(fake.hello().exchange_key, proto::Key{});  // a pinned client offers an exchange key

  // A server's answer to the robot's last HELLO from instance `sender`, signed by `by` (nullptr: unsigned).
  const proto::ExchangeKey exchange = proto::random_exchange_key();
  auto answer = [&](std::uint32_t sender, const proto::SigningKey* by) {
    proto::Hello h = FakeServer::answer_hello(o.parameters);
    h.exchange_key = exchange.public_key;
    h.challenge = fake.hello().challenge;
    std::vector<std::uint8_t> payload;
    proto::encode_hello(h, payload);
    if (by != nullptr) {
      const proto::Signature s = proto::sign_hello(3, sender, fake.client_id(), std::span(payload).first(proto::kHelloSignedSize), *by);
      std::copy(s.begin(), s.end(), payload.begin() + proto::kHelloSignedSize);
    }
    return payload;
  };
  auto snapshot_chunks = [&](std::uint64_t id) {
    LearnerParameters p = o.parameters;
    p.seed = id;
    Snapshot s = Learner(7, 2, p).snapshot();
    s.twin_weights.clear();  // as a server sends it: a robot acts on the first network only
    s.snapshot_id = id;
    std::vector<std::uint8_t> bytes = encode_snapshot(s);
    const proto::Signature signature = proto::sign_snapshot(3, id, bytes, server_key);
    bytes.insert(bytes.end(), signature.begin(), signature.end());
    std::vector<std::vector<std::uint8_t>> payloads;
    for (const auto& chunk : proto::split_snapshot(bytes, id, 1000)) {
      proto::encode_snapshot_chunk(chunk, payloads.emplace_back());
    }
    return payloads;
  };
  auto send_chunks = [&](std::uint64_t id, std::uint32_t sender, const proto::Key* key) {
    std::vector<std::vector<std::uint8_t>> sent;
    for (const auto& payload : snapshot_chunks(id)) {
      fake.send(proto::MessageType::snapshot_chunk, payload, sender, key);
      sent.push_back(fake.last());
    }
    return sent;
  };
  const auto rejected = [&](proto::DecodeError e) { return robot.stats().received_rejected[static_cast<std::size_t>(e)]; };

  // Key holders: an unsigned answer, and one signed by another key, are not followed...
  fake.send(proto::MessageType::hello, answer(42, nullptr));
  fake.send(proto::MessageType::hello, answer(42, &other));
  ASSERT_TRUE(testing::eventually(10s, [&] { return robot.stats().hellos_bad_signature == 2; }));
  // ...and snapshots the server signed, sent under the session key, are refused before assembly.
  send_chunks(9, 42, &testing::robot_key(3));
  ASSERT_TRUE(testing::eventually(10s, [&] { return rejected(proto::DecodeError::unauthenticated) >= 1; }));
  EXPECT_EQ(robot.stats().chunks_received, 0u);
  EXPECT_EQ(robot.stats().snapshots_applied, 0u);
  EXPECT_FALSE(robot.stats().server_alive);

  // The server: its signed answer is followed, its chunks under the pairwise key are applied.
  const std::optional<proto::PairKeys> pair = proto::server_pair_keys(exchange, fake.hello().exchange_key);
  ASSERT_TRUE(pair.has_value());
  const std::array<std::uint8_t, 16> answered = fake.hello().challenge;
  fake.send(proto::MessageType::hello, answer(42, &server_key));
  const std::vector<std::uint8_t> first_answer = fake.last();
  const auto first_chunks = send_chunks(5, 42, &pair->transmit);
  ASSERT_TRUE(testing::eventually(10s, [&] { return robot.stats().snapshots_applied == 1; }));
  EXPECT_EQ(robot.snapshot().snapshot_id, 5u);
  EXPECT_EQ(robot.stats().hellos_bad_signature, 2u);

  // A key holder stalling the assembler: chunks of id 2^64-1 posing as the server, under the
  // session key, fail the pairwise key's tag before they reach it; the server's next snapshot is applied.
  const auto chunks_before = robot.stats().chunks_received;
  const std::size_t forged = send_chunks(~std::uint64_t{0}, 42, &testing::robot_key(3)).size();
  ASSERT_TRUE(testing::eventually(10s, [&] { return rejected(proto::DecodeError::bad_tag) == forged; }))
      << rejected(proto::DecodeError::bad_tag) << " of " << forged;
  EXPECT_EQ(robot.stats().chunks_received, chunks_before);
  send_chunks(6, 42, &pair->transmit);
  ASSERT_TRUE(testing::eventually(10s, [&] { return robot.stats().snapshots_applied == 2; }));
  EXPECT_EQ(robot.snapshot().snapshot_id, 6u);

  // A restart: the robot's next HELLO carries a new challenge (the old one answered once).
  ASSERT_TRUE(fake.heard_hello(&answered));
  // A key holder posing as the restarted server (sender 43) with the first answer, re-signed as
  // instance 43 by another key, or replayed as is: none is a restart.
  fake.send(proto::MessageType::hello, answer(43, &other), 43);
  fake.send(first_answer);
  ASSERT_TRUE(testing::eventually(10s, [&] { return robot.stats().hellos_bad_signature == 3; }));
  EXPECT_EQ(robot.stats().server_restarts, 0u);
  // The real restart, signed over the new challenge, is followed at once.
  fake.send(proto::MessageType::hello, answer(43, &server_key), 43);
  ASSERT_TRUE(testing::eventually(10s, [&] { return robot.stats().server_restarts == 1; }));
  send_chunks(1, 43, &pair->transmit);
  ASSERT_TRUE(testing::eventually(10s, [&] { return robot.stats().snapshots_applied == 3; }));
  EXPECT_EQ(robot.snapshot().snapshot_id, 1u);  // a restarted server's ids start again
  // The first instance's datagrams, replayed, are refused: the server's earlier signed snapshot
  // does not come back.
  const auto replayed = rejected(proto::DecodeError::replayed);
  for (const auto& d : first_chunks) fake.send(d);
  fake.send(first_answer);
  ASSERT_TRUE(testing::eventually(10s, [&] { return rejected(proto::DecodeError::replayed) >= replayed + 1; }));
  EXPECT_EQ(robot.stats().snapshots_applied, 3u);
  EXPECT_EQ(robot.snapshot().snapshot_id, 1u);
}

// Floods (PROTOCOL.md §8, bounded cost): 40,000 HELLOs without the key,

// --insecure (a trusted lab network): untagged both ways, said in /status;
// a keyed client takes nothing from such a server.
TEST(ClientServerSecurity, AnInsecureServerServesOnlyInsecureClients) {
  ServerProcess server({"--think-threads", "1", "--insecure"});
  EXPECT_EQ(status_of(server)["authentication"], "off");
  ClientOptions plain = small_client(server.url(), 70);
  plain.key.reset();
  plain.unpinned = false;
  plain.insecure = true;
  Client open(plain);
  ASSERT_TRUE(open.wait_for_server(std::chrono::seconds(30)));
  Client keyed(small_client(server.url(), 71));
  ASSERT_TRUE(testing::eventually(30s, [&] {
    return status_of(server)["datagrams_rejected"]["bad_tag"].get<std::uint64_t>() >= 2;
  }));
  EXPECT_FALSE(keyed.wait_for_server(std::chrono::milliseconds(300)));
  EXPECT_TRUE(session_of(status_of(server), 71).is_null());
}

}  // namespace
}  // namespace wirefit
