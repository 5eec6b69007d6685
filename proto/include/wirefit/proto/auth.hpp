#pragma once
/// @file
/// Authentication of datagrams (PROTOCOL.md §8): a 32-byte pre-shared key
/// per session; over every datagram a 16-byte Poly1305 tag of the
/// ChaCha20-Poly1305 AEAD (RFC 8439, libsodium's
/// crypto_aead_chacha20poly1305_ietf) with the datagram as associated data
/// and its sender and sequence number as the nonce; and a sliding window over
/// each peer's sequence numbers that refuses replays, as DTLS and WireGuard
/// keep one. Key files hold the key as 64 hexadecimal digits and must not be
/// readable by group or others.

#include <array>
#include <bitset>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace wirefit::proto {

inline constexpr std::size_t kKeySize = 32;
inline constexpr std::size_t kTagSize = 16;
/// The nonce is the header's sender and sequence fields: bytes 12..23.
inline constexpr std::size_t kNonceOffset = 12, kNonceSize = 12;
using Key = std::array<std::uint8_t, kKeySize>;
using Tag = std::array<std::uint8_t, kTagSize>;

/// PROTOCOL.md §8: seal a payload in place under `key`: ChaCha20-Poly1305 encrypts it, with the
/// datagram's header `head` (28 bytes) as associated data and the header's bytes 12..23 (sender and
/// sequence number) as the nonce; returns the tag. A (sender, sequence) pair must never repeat
/// under one key: senders start their sequence at random_sequence_start().
Tag seal_payload(std::span<std::uint8_t> payload, std::span<const std::uint8_t> head, const Key& key) noexcept;
/// Whether `tag` seals `ciphertext` with `head` under `key` (checked in constant time, before
/// anything is decrypted); if it does, the plaintext is written to `plain` (at least as long as
/// the ciphertext, or the ciphertext itself). With `plain` null it only checks.
bool open_payload(std::span<const std::uint8_t> ciphertext, std::span<const std::uint8_t> head,
                  std::span<const std::uint8_t> tag, const Key& key, std::uint8_t* plain) noexcept;

/// A stateless cookie (PROTOCOL.md §8): the first 16 bytes of BLAKE2b keyed with `secret` over `bytes`.
std::array<std::uint8_t, 16> cookie_of(std::span<const std::uint8_t> bytes, const Key& secret) noexcept;

/// A fresh key from the operating system's random source.
Key random_key();
/// PROTOCOL.md §8, per-robot keys: session `session`'s key under a deployment's master key,
/// libsodium's crypto_kdf_derive_from_key (BLAKE2b keyed with the master, salt the session id as
/// a u64 LE, personalisation "wirefitS"). A server holding the master derives every session's
/// key; a robot given only its own (wirefit-keygen --robot) can tag, or read, nothing of another
/// session, nor derive the master or a sibling's key.
Key session_key(const Key& master, std::uint32_t session) noexcept;
/// The context of session_key's derivation: 8 bytes, as crypto_kdf takes it.
inline constexpr char kSessionKeyContext[9] = "wirefitS";
/// A sender's first sequence number: random, below 2^62, so that a sender id
/// used again (a restart, a chosen id) never repeats a nonce under its key.
std::uint64_t random_sequence_start();

/// Read a secret key file (a session key, a signing seed, a token): 64 hexadecimal digits, an
/// optional final newline, and nothing else, in a regular file not readable or writable by
/// group or others. Empty when read; otherwise what is wrong (the key is then unchanged).
std::string read_key_file(const std::string& path, Key& key);
/// A public key file begins with this, then its 64 hexadecimal digits (and an optional newline):
/// a secret key file given where a public key belongs is refused, not trusted.
inline constexpr std::string_view kPublicKeyPrefix = "wirefit-signing-public-key ";
/// Read a public key file (wirefit-keygen --signing's FILE.pub): kPublicKeyPrefix and the key, in a
/// regular file not writable by group or others. Empty when read; otherwise what is wrong.
std::string read_public_key_file(const std::string& path, Key& key);
/// A key written as exactly 64 hexadecimal digits; nullopt otherwise.
std::optional<Key> parse_key(std::string_view hex) noexcept;
/// Whether two keys are equal, compared in constant time.
bool keys_equal(const Key& a, const Key& b) noexcept;
/// Create a secret key file (mode 0600) holding `key`; refuses to overwrite. Empty when written.
std::string write_key_file(const std::string& path, const Key& key);
/// Create a public key file (mode 0644); refuses to overwrite. Empty when written.
std::string write_public_key_file(const std::string& path, const Key& key);

// ---- Snapshot signatures (PROTOCOL.md §8) -------------------------------
/// A server's Ed25519 key pair, made from its 32-byte seed (the signing key file).
struct SigningKey {
  std::array<std::uint8_t, 64> secret{};
  Key public_key{};
};
SigningKey signing_key_from_seed(const Key& seed);
inline constexpr std::size_t kSignatureSize = 64;
using Signature = std::array<std::uint8_t, kSignatureSize>;
/// Ed25519ph (RFC 8032, the SHA-512 prehash) over "wirefit snapshot",
/// the session (u32 LE), the snapshot id (u64 LE) and the snapshot's bytes.
Signature sign_snapshot(std::uint32_t session, std::uint64_t id, std::span<const std::uint8_t> snapshot,
                        const SigningKey& key) noexcept;
bool snapshot_signature_valid(std::uint32_t session, std::uint64_t id, std::span<const std::uint8_t> snapshot,
                              std::span<const std::uint8_t> signature, const Key& public_key) noexcept;

// ---- The restart handshake (PROTOCOL.md §8) ------------------------------
/// An X25519 key pair for one end of a handshake (libsodium's crypto_kx).
struct ExchangeKey {
  Key public_key{};
  Key secret{};
};
/// A fresh key pair from the operating system's random source.
ExchangeKey random_exchange_key();
/// The two keys one end of a handshake derives (crypto_kx): it tags what it sends to the other
/// end with `transmit`, and checks what it receives from it with `receive`. The server's transmit
/// key is the client's receive key and the other way round.
struct PairKeys {
  Key transmit{};
  Key receive{};
};
/// The server's pair for one client, from the server's exchange key pair and the client's public
/// key; nullopt when the client's key is unusable (for example of low order).
std::optional<PairKeys> server_pair_keys(const ExchangeKey& server, const Key& client_public) noexcept;
/// The client's pair for one server instance.
std::optional<PairKeys> client_pair_keys(const ExchangeKey& client, const Key& server_public) noexcept;
/// Ed25519 (RFC 8032) over "wirefit hello", the session (u32 LE), the
/// server's sender id, the client's sender id (u32 LE each) and the server's
/// HELLO payload up to its signature (which holds the client's challenge and
/// the server's exchange key).
Signature sign_hello(std::uint32_t session, std::uint32_t server, std::uint32_t client,
                     std::span<const std::uint8_t> payload, const SigningKey& key) noexcept;
bool hello_signature_valid(std::uint32_t session, std::uint32_t server, std::uint32_t client,
                           std::span<const std::uint8_t> payload, std::span<const std::uint8_t> signature,
                           const Key& public_key) noexcept;
/// 16 random bytes: a client's challenge in its HELLO.
std::array<std::uint8_t, 16> random_challenge();

/// Per-source token buckets (PROTOCOL.md §8): each source may send `rate`
/// datagrams a second on average, in bursts of up to `burst`. Sources (their
/// address bytes and port) are hashed with SipHash under a random key into a
/// fixed number of buckets, so the memory is fixed and nobody can aim at
/// another's bucket. A rate of 0 takes everything.
class SourceRateLimiter {
 public:
  explicit SourceRateLimiter(double rate, double burst, std::size_t buckets = 4096);
  /// Whether a datagram from `source` arriving at `now_ns` (a steady clock) may be taken.
  bool allow(std::span<const std::uint8_t> source, std::int64_t now_ns) noexcept;

 private:
  struct Bucket {
    double tokens = 0;
    std::int64_t at_ns = 0;
    bool used = false;
  };
  double rate_, burst_;
  std::vector<Bucket> buckets_;
  std::array<std::uint8_t, 16> key_{};
};

/// A sliding window over one peer's sequence numbers (RFC 6479's bitmap):
/// a number is fresh if it is above every number seen, or within the last
/// `kSize` and not seen yet. Anything older or repeated is a replay.
class ReplayWindow {
 public:
  static constexpr std::uint64_t kSize = 1024;
  /// Whether `sequence` is fresh; if it is, it is marked seen.
  bool accept(std::uint64_t sequence) noexcept;
  /// Whether `sequence` is fresh, marking nothing.
  bool fresh(std::uint64_t sequence) const noexcept {
    if (!any_ || sequence > highest_) return true;
    return highest_ - sequence < kSize && !seen_.test(sequence % kSize);
  }
  std::uint64_t highest() const noexcept { return highest_; }

 private:
  bool any_ = false;
  std::uint64_t highest_ = 0;
  std::bitset<kSize> seen_;  // bit (s % kSize) for s in (highest - kSize, highest]
};

}  // namespace wirefit::proto
