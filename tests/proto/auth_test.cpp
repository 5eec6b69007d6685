// PROTOCOL.md §8: sealed datagrams, the replay window and key files, against
// libsodium called directly and hand-worked windows.
#include <gtest/gtest.h>
#include <sodium.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "wirefit/proto/byte_io.hpp"
#include "wirefit/proto/auth.hpp"
#include "wirefit/proto/datagram.hpp"

namespace wirefit::proto {
namespace {

Key key_of(std::uint8_t first) {
  Key k{};
  for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<std::uint8_t>(first + i);
  return k;
}

std::vector<std::uint8_t> tagged(const Key* key, std::size_t payload_size = 20) {
  std::vector<std::uint8_t> payload(payload_size);
  for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(3 * i);
  std::vector<std::uint8_t> out;
  encode_message(MessageType::heartbeat, 9, 10, 11, payload, out, key);
  return out;
}

void reseal(std::vector<std::uint8_t>& d) {
  const std::uint32_t crc = wirefit::crc32_of(std::span(d).first(d.size() - 4));
  for (int i = 0; i < 4; ++i) d[d.size() - 4 + i] = static_cast<std::uint8_t>(crc >> (8 * i));
}

// §8: the flag, the payload sealed and the 16-byte tag after it: ChaCha20-Poly1305
// encrypting the payload, the header as associated data, the sender and sequence
// fields as the nonce (libsodium called here by hand). Nothing of the plaintext is
// on the wire; a receiver with the key opens it.
TEST(Auth, ThePayloadIsSealedWithChaCha20Poly1305UnderTheHeader) {
  const Key key = key_of(1);
  const auto d = tagged(&key);
  ASSERT_EQ(d.size(), kOverhead + 20 + kTagSize);
  EXPECT_EQ(d[7], kAuthenticated);
  const std::array<std::uint8_t, 12> nonce{10, 0, 0, 0, 11, 0, 0, 0, 0, 0, 0, 0};  // sender 10, sequence 11
  EXPECT_TRUE(std::equal(nonce.begin(), nonce.end(), d.begin() + kNonceOffset));
  const std::vector<std::uint8_t> plaintext = [] {
    std::vector<std::uint8_t> p(20);
    for (std::size_t i = 0; i < p.size(); ++i) p[i] = static_cast<std::uint8_t>(3 * i);
    return p;
  }();
  std::vector<std::uint8_t> want(20);
  std::array<std::uint8_t, 16> want_tag{};
  unsigned long long length = 0;
  crypto_aead_chacha20poly1305_ietf_encrypt_detached(want.data(), want_tag.data(), &length, plaintext.data(),
                                                     plaintext.size(), d.data(), kHeaderSize, nullptr, nonce.data(),
                                                     key.data());
  EXPECT_TRUE(std::equal(want.begin(), want.end(), d.begin() + kHeaderSize)) << "the payload is the ciphertext";
  EXPECT_TRUE(std::equal(want_tag.begin(), want_tag.end(), d.begin() + kHeaderSize + 20));
  EXPECT_FALSE(std::equal(plaintext.begin(), plaintext.end(), d.begin() + kHeaderSize)) << "nothing in the clear";
  DatagramView v;
  ASSERT_EQ(decode_datagram(d, v), DecodeError::ok);
  EXPECT_TRUE(v.authenticated());
  EXPECT_EQ(v.payload.size(), 20u);
  std::vector<std::uint8_t> plain(kMaxDatagram);
  EXPECT_EQ(unseal(v, &key, plain), DecodeError::ok);
  EXPECT_EQ(std::vector<std::uint8_t>(v.payload.begin(), v.payload.end()), plaintext);
  EXPECT_EQ(v.payload.data(), plain.data()) << "the view is of the receiver's buffer";
}

TEST(Auth, AWrongKeyAMissingTagOrAnEditedByteIsRefused) {
  const Key key = key_of(1), other = key_of(2);
  std::vector<std::uint8_t> plain(kMaxDatagram, 0xee);
  DatagramView v;
  auto d = tagged(&key);
  ASSERT_EQ(decode_datagram(d, v), DecodeError::ok);
  const auto received = v.payload;
  EXPECT_EQ(unseal(v, &other, plain), DecodeError::bad_tag);
  EXPECT_EQ(v.payload.data(), received.data()) << "a refusal leaves the view as it was";
  EXPECT_NE(plain[1], 3) << "and decrypts nothing (the plaintext's second byte is 3)";
  EXPECT_EQ(unseal(v, nullptr, plain), DecodeError::bad_tag);  // a receiver without keys takes no tags
  EXPECT_EQ(unseal(v, &key, std::span(plain).first(19)), DecodeError::oversize) << "a buffer too small";
  const auto unsealed = tagged(nullptr);
  ASSERT_EQ(decode_datagram(unsealed, v), DecodeError::ok);
  EXPECT_FALSE(v.authenticated());
  EXPECT_EQ(unseal(v, &key, plain), DecodeError::unauthenticated);
  EXPECT_EQ(unseal(v, nullptr, plain), DecodeError::ok);
  // Every byte of header, payload and tag, edited with a valid CRC after it.
  for (std::size_t i = 0; i < d.size() - 4; ++i) {
    if (i < 8 || (i >= 24 && i < 28)) continue;  // magic, version, type, flags, length: refused before
    auto bad = d;
    bad[i] ^= 0x20;
    reseal(bad);
    ASSERT_EQ(decode_datagram(bad, v), DecodeError::ok) << i;
    EXPECT_EQ(unseal(v, &key, plain), DecodeError::bad_tag) << i;
  }
  // Stripping the tag and the flag leaves an untagged datagram: refused as such.
  auto stripped = std::vector<std::uint8_t>(d.begin(), d.begin() + kHeaderSize + 20);
  stripped[7] = 0;
  stripped.resize(stripped.size() + 4);
  reseal(stripped);
  ASSERT_EQ(decode_datagram(stripped, v), DecodeError::ok);
  EXPECT_EQ(unseal(v, &key, plain), DecodeError::unauthenticated);
}

TEST(Auth, TheReplayWindowTakesEachNumberOnceAndNothingTooOld) {
  ReplayWindow w;
  EXPECT_TRUE(w.accept(5));
  EXPECT_FALSE(w.accept(5));
  EXPECT_TRUE(w.accept(3));  // late, but within the window and new
  EXPECT_FALSE(w.accept(3));
  EXPECT_TRUE(w.accept(6));
  EXPECT_TRUE(w.accept(6 + ReplayWindow::kSize - 1));
  EXPECT_FALSE(w.fresh(6));                          // seen, still in the window
  EXPECT_TRUE(w.fresh(7));                           // in the window, never seen
  EXPECT_FALSE(w.accept(6 + ReplayWindow::kSize - 1 - ReplayWindow::kSize));  // fell out: too old
  EXPECT_TRUE(w.accept(100000));                     // a jump clears what it slides past
  EXPECT_TRUE(w.fresh(100000 - 5));
  EXPECT_FALSE(w.fresh(100000 - ReplayWindow::kSize));
  EXPECT_FALSE(w.accept(100000));
  ReplayWindow zero;
  EXPECT_TRUE(zero.accept(0));
  EXPECT_FALSE(zero.accept(0));
}

TEST(Auth, EachSourceHasItsOwnTokenBucket) {
  SourceRateLimiter limiter(10.0, 5.0);  // 10 a second, bursts of 5
  const std::array<std::uint8_t, 3> a{1, 2, 3}, b{1, 2, 4};
  constexpr std::int64_t s = 1'000'000'000;
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(limiter.allow(a, 0)) << i;
  EXPECT_FALSE(limiter.allow(a, 0));               // the burst is spent
  EXPECT_TRUE(limiter.allow(b, 0));                // another source is not
  EXPECT_FALSE(limiter.allow(a, s / 20));          // half a token back
  EXPECT_TRUE(limiter.allow(a, s / 10));           // one token back after 0.1 s
  EXPECT_FALSE(limiter.allow(a, s / 10));
  int taken = 0;
  for (int i = 0; i < 100; ++i) taken += limiter.allow(a, 100 * s) ? 1 : 0;  // long idle: a full burst, no more
  EXPECT_EQ(taken, 5);
  taken = 0;
  for (int ms = 0; ms < 10000; ++ms) taken += limiter.allow(b, 200 * s + ms * (s / 1000)) ? 1 : 0;  // 10 s at 1 kHz
  EXPECT_NEAR(taken, 5 + 100, 1);  // the burst, then the rate
  SourceRateLimiter off(0.0, 0.0);
  for (int i = 0; i < 1000; ++i) EXPECT_TRUE(off.allow(a, 0));
}

TEST(Auth, SequencesStartAtRandomBelowTwoToThe62) {
  std::set<std::uint64_t> starts;
  for (int i = 0; i < 100; ++i) {
    const std::uint64_t s = random_sequence_start();
    EXPECT_LT(s, std::uint64_t{1} << 62);
    starts.insert(s);
  }
  EXPECT_EQ(starts.size(), 100u);
}

// Ed25519ph as RFC 8032 §7.3 gives it ("abc"), through the calls sign_snapshot makes.
TEST(Auth, Ed25519phMatchesRfc8032) {
  const auto hex = [](const std::string& s) {
    std::vector<std::uint8_t> out;
    for (std::size_t i = 0; i + 1 < s.size(); i += 2) out.push_back(static_cast<std::uint8_t>(std::stoi(s.substr(i, 2), nullptr, 16)));
    return out;
  };
  Key seed{};
  const auto seed_bytes = hex("833fe62409237b9d62ec77587520911e9a759cec1d19755b7da901b96dca3d42");
  std::copy(seed_bytes.begin(), seed_bytes.end(), seed.begin());
  const SigningKey k = signing_key_from_seed(seed);
  EXPECT_EQ(std::vector<std::uint8_t>(k.public_key.begin(), k.public_key.end()),
            hex("ec172b93ad5e563bf4932c70e1245034c35467ef2efd4d64ebf819683467e2bf"));
  crypto_sign_state state;
  crypto_sign_init(&state);
  const unsigned char abc[] = {'a', 'b', 'c'};
  crypto_sign_update(&state, abc, 3);
  std::array<std::uint8_t, 64> signature{};
  crypto_sign_final_create(&state, signature.data(), nullptr, k.secret.data());
  EXPECT_EQ(std::vector<std::uint8_t>(signature.begin(), signature.end()),
            hex("98a70222f0b8121aa9d30f813d683f809e462b469c7ff87639499bb94e6dae41"
                "31f85042463c2a355a2003d062adf5aaa10b8c61e636062aaad11c2a26083406"));
}

// §8: the signed message is "wirefit snapshot", the session and the id (little-endian), the snapshot.
TEST(Auth, ASnapshotSignatureCoversSessionIdAndEveryByte) {
  const SigningKey server = signing_key_from_seed(random_key()), other = signing_key_from_seed(random_key());
  std::vector<std::uint8_t> snapshot(3000);
  for (std::size_t i = 0; i < snapshot.size(); ++i) snapshot[i] = static_cast<std::uint8_t>(i * 13);
  const Signature s = sign_snapshot(0x01020304, 0x1122334455667788ULL, snapshot, server);
  crypto_sign_state state;
  crypto_sign_init(&state);
  const std::string context = "wirefit snapshot";
  crypto_sign_update(&state, reinterpret_cast<const unsigned char*>(context.data()), context.size());
  const unsigned char ids[] = {4, 3, 2, 1, 0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11};
  crypto_sign_update(&state, ids, sizeof ids);
  crypto_sign_update(&state, snapshot.data(), snapshot.size());
  Signature by_hand{};
  crypto_sign_final_create(&state, by_hand.data(), nullptr, server.secret.data());
  EXPECT_EQ(s, by_hand);  // Ed25519 is deterministic
  EXPECT_TRUE(snapshot_signature_valid(0x01020304, 0x1122334455667788ULL, snapshot, s, server.public_key));
  EXPECT_FALSE(snapshot_signature_valid(0x01020304, 0x1122334455667788ULL, snapshot, s, other.public_key));
  EXPECT_FALSE(snapshot_signature_valid(0x01020305, 0x1122334455667788ULL, snapshot, s, server.public_key));
  EXPECT_FALSE(snapshot_signature_valid(0x01020304, 0x1122334455667789ULL, snapshot, s, server.public_key));
  EXPECT_FALSE(snapshot_signature_valid(0x01020304, 0x1122334455667788ULL, snapshot,
                                        std::span(s).first(63), server.public_key));
  for (std::size_t i = 0; i < snapshot.size(); i += 97) {
    auto bad = snapshot;
    bad[i] ^= 1;
    EXPECT_FALSE(snapshot_signature_valid(0x01020304, 0x1122334455667788ULL, bad, s, server.public_key)) << i;
  }
}

TEST(Auth, KeyFilesAreHexOwnerOnlyAndNeverOverwritten) {
  const auto dir = std::filesystem::temp_directory_path() / ("wirefit-auth-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "session.key").string();
  const Key key = random_key();
  ASSERT_EQ(write_key_file(path, key), "");
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_EQ(std::filesystem::file_size(path), 65u);
  Key read{};
  ASSERT_EQ(read_key_file(path, read), "");
  EXPECT_EQ(read, key);
  EXPECT_NE(write_key_file(path, key_of(7)), "");  // exists: not overwritten
  ASSERT_EQ(read_key_file(path, read), "");
  EXPECT_EQ(read, key);
  EXPECT_NE(random_key(), key);
  // Readable by others: refused, and the key given is unchanged.
  std::filesystem::permissions(path, std::filesystem::perms::others_read, std::filesystem::perm_options::add);
  Key untouched = key_of(9);
  EXPECT_NE(read_key_file(path, untouched).find("readable by group or others"), std::string::npos);
  EXPECT_EQ(untouched, key_of(9));
  const auto write = [&](const std::string& name, const std::string& text) {
    const std::string p = (dir / name).string();
    std::ofstream(p) << text;
    std::filesystem::permissions(p, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
    return p;
  };
  const std::string hex64(64, 'a');
  EXPECT_EQ(read_key_file(write("upper.key", std::string(64, 'F')), untouched), "");
  EXPECT_EQ(untouched[0], 0xff);
  for (const std::string& bad : {hex64.substr(1), hex64 + "a", hex64 + "\n\n", std::string(63, 'a') + "g",
                                 std::string(), hex64 + " "}) {
    EXPECT_NE(read_key_file(write("bad.key", bad), untouched), "") << bad;
  }
  EXPECT_NE(read_key_file((dir / "missing.key").string(), untouched), "");
  EXPECT_NE(read_key_file(dir.string(), untouched), "");  // a directory
  // A public key may be readable by anyone, and is written so, after its prefix; it must not be
  // writable by others (anyone could swap the key a robot pins), and a secret key file given as a
  // public key (the signing seed itself, a session key) is refused, as is a public key as a secret.
  const std::string pub = (dir / "server.pub").string();
  ASSERT_EQ(write_public_key_file(pub, key), "");
  ASSERT_EQ(::stat(pub.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0644u);
  EXPECT_EQ(std::filesystem::file_size(pub), kPublicKeyPrefix.size() + 65);
  {
    std::ifstream in(pub);
    std::string word;
    in >> word;
    EXPECT_EQ(word + " ", kPublicKeyPrefix);
  }
  Key pinned = key_of(3);
  EXPECT_EQ(read_public_key_file(pub, pinned), "");
  EXPECT_EQ(pinned, key);
  const Key before = untouched;
  EXPECT_NE(read_key_file(pub, untouched), "");  // not as a secret
  EXPECT_EQ(untouched, before);
  EXPECT_NE(write_public_key_file(pub, key_of(7)), "");  // exists: not overwritten
  std::filesystem::permissions(pub, std::filesystem::perms::others_write, std::filesystem::perm_options::add);
  EXPECT_NE(read_public_key_file(pub, pinned).find("writable by group or others"), std::string::npos);
  std::filesystem::permissions(pub, std::filesystem::perms::others_write, std::filesystem::perm_options::remove);
  std::filesystem::permissions(pub, std::filesystem::perms::group_write, std::filesystem::perm_options::add);
  EXPECT_NE(read_public_key_file(pub, pinned).find("writable by group or others"), std::string::npos);
  pinned = key_of(3);
  EXPECT_NE(read_public_key_file(write("seed.key", hex64 + "\n"), pinned).find("a secret key file"), std::string::npos);
  const std::string prefix(kPublicKeyPrefix);
  for (const std::string& bad : {prefix + hex64.substr(1), prefix + hex64 + "a", hex64.substr(0, 20), prefix,
                                 "wirefit-signing-public-kez " + hex64, prefix + " " + hex64}) {
    EXPECT_NE(read_public_key_file(write("bad.pub", bad), pinned), "") << bad;
  }
  EXPECT_EQ(pinned, key_of(3));
  EXPECT_EQ(read_public_key_file(write("ok.pub", prefix + std::string(64, 'A')), pinned), "") << "no final newline";
  EXPECT_EQ(pinned[0], 0xaa);
  std::filesystem::remove_all(dir);
}

// The restart handshake (PROTOCOL.md §8): both ends derive one pair of keys
// (crypto_kx by hand: the server's transmit key is the client's receive key
// and the other way round; the two directions differ), another client or
// server derives another, and a public key of low order (here all zeros)
// gives none.
TEST(Auth, BothEndsOfAHandshakeDeriveOnePairOfKeys) {
  const ExchangeKey server = random_exchange_key(), client = random_exchange_key(), other = random_exchange_key();
  const auto at_server = server_pair_keys(server, client.public_key);
  const auto at_client = client_pair_keys(client, server.public_key);
  ASSERT_TRUE(at_server && at_client);
  EXPECT_EQ(at_server->transmit, at_client->receive);
  EXPECT_EQ(at_server->receive, at_client->transmit);
  EXPECT_NE(at_server->transmit, at_server->receive);
  Key rx{}, tx{};
  ASSERT_EQ(crypto_kx_server_session_keys(rx.data(), tx.data(), server.public_key.data(), server.secret.data(),
                                          client.public_key.data()), 0);
  EXPECT_EQ(tx, at_server->transmit);
  EXPECT_EQ(rx, at_server->receive);
  EXPECT_NE(server_pair_keys(server, other.public_key)->transmit, at_server->transmit);
  EXPECT_NE(client_pair_keys(client, other.public_key)->receive, at_client->receive);
  EXPECT_FALSE(server_pair_keys(server, Key{}).has_value());
  EXPECT_FALSE(client_pair_keys(client, Key{}).has_value());
}

// Per-robot keys (PROTOCOL.md §8): a session's key is BLAKE2b keyed with the master over nothing,
// salted with the session id (u64 LE, then eight zero bytes) and personalised with "wirefitS"
// (then eight zero bytes), 32 bytes: computed here by hand with BLAKE2b itself. Each session's
// differs, each master's differs, and none is the master.
TEST(Auth, ASessionsKeyIsBlake2bOfTheMasterSaltedWithTheSession) {
  const Key master = random_key(), other = random_key();
  for (const std::uint32_t session : {1u, 2u, 77u, 0xffffffffu}) {
    std::array<std::uint8_t, crypto_generichash_blake2b_SALTBYTES> salt{};
    std::array<std::uint8_t, crypto_generichash_blake2b_PERSONALBYTES> personal{};
    for (int i = 0; i < 4; ++i) salt[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(session >> (8 * i));
    const std::string context = "wirefitS";
    std::copy(context.begin(), context.end(), personal.begin());
    Key expected{};
    ASSERT_EQ(crypto_generichash_blake2b_salt_personal(expected.data(), expected.size(), nullptr, 0, master.data(),
                                                       master.size(), salt.data(), personal.data()),
              0);
    EXPECT_EQ(session_key(master, session), expected) << session;
    EXPECT_NE(session_key(master, session), master);
    EXPECT_NE(session_key(other, session), expected);
  }
  EXPECT_NE(session_key(master, 1), session_key(master, 2));
  EXPECT_EQ(session_key(master, 5), session_key(master, 5));
}

// A HELLO signature covers the session, both sender ids and every byte of
// the payload it signs (the challenge and the exchange key among them), and
// only the signing key makes one.
TEST(Auth, AHelloSignatureCoversSessionBothIdsAndEveryByte) {
  const SigningKey key = signing_key_from_seed(random_key()), other = signing_key_from_seed(random_key());
  std::vector<std::uint8_t> payload(175);
  for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(i * 7);
  const Signature s = sign_hello(3, 42, 77, payload, key);
  EXPECT_TRUE(hello_signature_valid(3, 42, 77, payload, s, key.public_key));
  EXPECT_FALSE(hello_signature_valid(4, 42, 77, payload, s, key.public_key));
  EXPECT_FALSE(hello_signature_valid(3, 43, 77, payload, s, key.public_key));
  EXPECT_FALSE(hello_signature_valid(3, 42, 78, payload, s, key.public_key));
  EXPECT_FALSE(hello_signature_valid(3, 42, 77, payload, s, other.public_key));
  EXPECT_FALSE(hello_signature_valid(3, 42, 77, payload, sign_hello(3, 42, 77, payload, other), key.public_key));
  EXPECT_FALSE(hello_signature_valid(3, 42, 77, payload, std::span(s).first(63), key.public_key));
  for (std::size_t i = 0; i < payload.size(); ++i) {
    auto edited = payload;
    edited[i] ^= 1;
    ASSERT_FALSE(hello_signature_valid(3, 42, 77, edited, s, key.public_key)) << i;
  }
  // Ed25519ph over the documented message, by hand: "wirefit hello", then session, server and client (u32 LE).
  std::vector<std::uint8_t> message{'w', 'i', 'r', 'e', 'f', 'i', 't', ' ', 'h', 'e', 'l', 'l', 'o',
                                    3, 0, 0, 0, 42, 0, 0, 0, 77, 0, 0, 0};
  message.insert(message.end(), payload.begin(), payload.end());
  crypto_sign_state state;
  crypto_sign_init(&state);
  crypto_sign_update(&state, message.data(), message.size());
  Signature copy = s;
  EXPECT_EQ(crypto_sign_final_verify(&state, copy.data(), key.public_key.data()), 0);
  EXPECT_NE(random_challenge(), random_challenge());
}

}  // namespace
}  // namespace wirefit::proto
