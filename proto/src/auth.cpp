#include "wirefit/proto/auth.hpp"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string_view>

namespace wirefit::proto {

namespace {

void ensure_sodium() {
  static const int ready = sodium_init();  // thread-safe; 1 if already initialised
  if (ready < 0) throw std::runtime_error("libsodium cannot be initialised");
}

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

static_assert(kKeySize == crypto_aead_chacha20poly1305_ietf_KEYBYTES);
static_assert(kTagSize == crypto_aead_chacha20poly1305_ietf_ABYTES);
static_assert(kNonceSize == crypto_aead_chacha20poly1305_ietf_NPUBBYTES);

Tag seal_payload(std::span<std::uint8_t> payload, std::span<const std::uint8_t> head, const Key& key) noexcept {
  // PROTOCOL.md §8: ChaCha20-Poly1305 (RFC 8439), the payload encrypted in place, the header as
  // associated data, the header's bytes 12..23 as the nonce.
  static const int ready = sodium_init();  // picks the fastest implementation for this CPU
  static_cast<void>(ready);
  Tag tag{};
  if (head.size() < kNonceOffset + kNonceSize) return tag;
  unsigned long long length = 0;
  crypto_aead_chacha20poly1305_ietf_encrypt_detached(payload.data(), tag.data(), &length, payload.data(),
                                                     payload.size(), head.data(), head.size(), nullptr,
                                                     head.data() + kNonceOffset, key.data());
  return tag;
}

bool open_payload(std::span<const std::uint8_t> ciphertext, std::span<const std::uint8_t> head,
                  std::span<const std::uint8_t> tag, const Key& key, std::uint8_t* plain) noexcept {
  if (tag.size() != kTagSize || head.size() < kNonceOffset + kNonceSize) return false;
  static const int ready = sodium_init();
  static_cast<void>(ready);
  // The library checks the tag (in constant time) before it decrypts anything; with no output it
  // only checks.
  return crypto_aead_chacha20poly1305_ietf_decrypt_detached(plain, nullptr, ciphertext.data(), ciphertext.size(),
                                                            tag.data(), head.data(), head.size(),
                                                            head.data() + kNonceOffset, key.data()) == 0;
}

std::uint64_t random_sequence_start() {
  ensure_sodium();
  std::uint64_t start = 0;
  randombytes_buf(&start, sizeof start);
  return start >> 2;  // below 2^62: no instance ever wraps
}

std::array<std::uint8_t, 16> cookie_of(std::span<const std::uint8_t> bytes, const Key& secret) noexcept {
  std::array<std::uint8_t, 16> out{};
  crypto_generichash(out.data(), out.size(), bytes.data(), bytes.size(), secret.data(), secret.size());
  return out;
}

Key random_key() {
  ensure_sodium();
  Key key{};
  randombytes_buf(key.data(), key.size());
  return key;
}

Key session_key(const Key& master, std::uint32_t session) noexcept {
  static_assert(sizeof(kSessionKeyContext) - 1 == crypto_kdf_CONTEXTBYTES && kKeySize == crypto_kdf_KEYBYTES);
  Key key{};
  crypto_kdf_derive_from_key(key.data(), key.size(), session, kSessionKeyContext, master.data());
  return key;
}

namespace {

// The text of a key file (at most `limit` bytes are read): a regular file, not readable or written
// by group or others when it is a secret, not written by them when it is public. Empty when read.
std::string read_key_text(const std::string& path, bool secret, std::size_t limit, std::string& text) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) return path + ": " + std::strerror(errno);
  struct stat st {};
  std::string error;
  text.assign(limit, '\0');
  ssize_t n = 0;
  if (::fstat(fd, &st) != 0) {
    error = path + ": " + std::strerror(errno);
  } else if (!S_ISREG(st.st_mode)) {
    error = path + ": not a regular file";
  } else if (secret && (st.st_mode & 077) != 0) {
    error = path + ": readable by group or others (chmod 600 it)";
  } else if (!secret && (st.st_mode & 022) != 0) {
    error = path + ": writable by group or others, so anyone could put another key in it (chmod 644 it)";
  } else if ((n = ::read(fd, text.data(), text.size())) < 0) {
    error = path + ": " + std::strerror(errno);
  }
  ::close(fd);
  text.resize(n < 0 ? 0 : static_cast<std::size_t>(n));
  return error;
}

// `text` less one final newline, if it has one.
std::string_view without_newline(std::string_view text) {
  return !text.empty() && text.back() == '\n' ? text.substr(0, text.size() - 1) : text;
}

std::string write_key_text(const std::string& path, std::string_view text, mode_t mode) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, mode);
  if (fd < 0) return path + ": " + std::strerror(errno);
  std::string error;
  if (::write(fd, text.data(), text.size()) != static_cast<ssize_t>(text.size()) || ::fsync(fd) != 0) {
    error = path + ": " + std::strerror(errno);
  }
  ::close(fd);
  if (!error.empty()) ::unlink(path.c_str());
  return error;
}

std::string hex_of(const Key& key) {
  static constexpr char digits[] = "0123456789abcdef";
  std::string hex;
  for (const std::uint8_t b : key) hex += {digits[b >> 4], digits[b & 15]};
  return hex;
}

}  // namespace

std::optional<Key> parse_key(std::string_view hex) noexcept {
  if (hex.size() != 2 * kKeySize) return std::nullopt;
  Key key{};
  for (std::size_t i = 0; i < kKeySize; ++i) {
    const int hi = hex_value(hex[2 * i]), lo = hex_value(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) return std::nullopt;
    key[i] = static_cast<std::uint8_t>(hi * 16 + lo);
  }
  return key;
}

bool keys_equal(const Key& a, const Key& b) noexcept { return sodium_memcmp(a.data(), b.data(), a.size()) == 0; }

std::string read_key_file(const std::string& path, Key& key) {
  std::string text;
  if (std::string error = read_key_text(path, true, 2 * kKeySize + 2, text); !error.empty()) return error;
  const std::optional<Key> read = parse_key(without_newline(text));
  if (!read) {
    if (without_newline(text).substr(0, kPublicKeyPrefix.size()) == kPublicKeyPrefix) {
      return path + ": a public key (wirefit-keygen --signing's FILE.pub), not a secret key";
    }
    return path + ": not a key (64 hexadecimal digits; wirefit-keygen makes one)";
  }
  key = *read;
  return {};
}

std::string read_public_key_file(const std::string& path, Key& key) {
  std::string text;
  if (std::string error = read_key_text(path, false, kPublicKeyPrefix.size() + 2 * kKeySize + 2, text);
      !error.empty()) {
    return error;
  }
  const std::string_view line = without_newline(text);
  const std::optional<Key> read = line.substr(0, kPublicKeyPrefix.size()) == kPublicKeyPrefix
                                      ? parse_key(line.substr(kPublicKeyPrefix.size()))
                                      : std::nullopt;
  if (!read) {
    // A bare key is a secret (a session key, or the signing seed itself): a robot must not hold it.
    if (parse_key(line)) return path + ": a secret key file, not a public key: give the FILE.pub wirefit-keygen --signing made";
    return path + ": not a public key ('" + std::string(kPublicKeyPrefix) + "' and 64 hexadecimal digits)";
  }
  key = *read;
  return {};
}

std::string write_key_file(const std::string& path, const Key& key) {
  return write_key_text(path, hex_of(key) + "\n", 0600);
}

std::string write_public_key_file(const std::string& path, const Key& key) {
  return write_key_text(path, std::string(kPublicKeyPrefix) + hex_of(key) + "\n", 0644);
}

SigningKey signing_key_from_seed(const Key& seed) {
  ensure_sodium();
  SigningKey k;
  static_assert(sizeof k.secret == crypto_sign_SECRETKEYBYTES && sizeof k.public_key == crypto_sign_PUBLICKEYBYTES);
  crypto_sign_seed_keypair(k.public_key.data(), k.secret.data(), seed.data());
  return k;
}

namespace {

// PROTOCOL.md §8: every signature is Ed25519ph over a context string, 12 bytes of ids and the
// signed bytes, streamed into the prehash (nothing is concatenated).
using SignedIds = std::array<std::uint8_t, 12>;

void prehash(crypto_sign_state& state, std::string_view context, const SignedIds& ids,
             std::span<const std::uint8_t> bytes) noexcept {
  crypto_sign_init(&state);
  crypto_sign_update(&state, reinterpret_cast<const unsigned char*>(context.data()), context.size());
  crypto_sign_update(&state, ids.data(), ids.size());
  crypto_sign_update(&state, bytes.data(), bytes.size());
}

Signature sign_prehashed(std::string_view context, const SignedIds& ids, std::span<const std::uint8_t> bytes,
                         const SigningKey& key) noexcept {
  static_assert(kSignatureSize == crypto_sign_BYTES);
  crypto_sign_state state;
  prehash(state, context, ids, bytes);
  Signature signature{};
  crypto_sign_final_create(&state, signature.data(), nullptr, key.secret.data());
  return signature;
}

bool prehashed_valid(std::string_view context, const SignedIds& ids, std::span<const std::uint8_t> bytes,
                     std::span<const std::uint8_t> signature, const Key& public_key) noexcept {
  if (signature.size() != kSignatureSize) return false;
  static const int ready = sodium_init();
  static_cast<void>(ready);
  crypto_sign_state state;
  prehash(state, context, ids, bytes);
  Signature copy{};
  std::copy(signature.begin(), signature.end(), copy.begin());
  return crypto_sign_final_verify(&state, copy.data(), public_key.data()) == 0;
}

// Little-endian `n` bytes of `v` at `at`.
void put(SignedIds& ids, std::size_t at, std::uint64_t v, int n) noexcept {
  for (int i = 0; i < n; ++i) ids[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v >> (8 * i));
}

// The snapshot's: its session (u32) and id (u64).
SignedIds snapshot_ids(std::uint32_t session, std::uint64_t id) noexcept {
  SignedIds ids{};
  put(ids, 0, session, 4);
  put(ids, 4, id, 8);
  return ids;
}

// A server HELLO's: the session, the server's and the client's sender ids (u32 each).
SignedIds hello_ids(std::uint32_t session, std::uint32_t server, std::uint32_t client) noexcept {
  SignedIds ids{};
  put(ids, 0, session, 4);
  put(ids, 4, server, 4);
  put(ids, 8, client, 4);
  return ids;
}

constexpr std::string_view kSnapshotContext = "wirefit snapshot", kHelloContext = "wirefit hello";

}  // namespace

Signature sign_snapshot(std::uint32_t session, std::uint64_t id, std::span<const std::uint8_t> snapshot,
                        const SigningKey& key) noexcept {
  return sign_prehashed(kSnapshotContext, snapshot_ids(session, id), snapshot, key);
}

bool snapshot_signature_valid(std::uint32_t session, std::uint64_t id, std::span<const std::uint8_t> snapshot,
                              std::span<const std::uint8_t> signature, const Key& public_key) noexcept {
  return prehashed_valid(kSnapshotContext, snapshot_ids(session, id), snapshot, signature, public_key);
}

ExchangeKey random_exchange_key() {
  ensure_sodium();
  static_assert(crypto_kx_PUBLICKEYBYTES == kKeySize && crypto_kx_SECRETKEYBYTES == kKeySize &&
                crypto_kx_SESSIONKEYBYTES == kKeySize);
  ExchangeKey k;
  crypto_kx_keypair(k.public_key.data(), k.secret.data());
  return k;
}

std::optional<PairKeys> server_pair_keys(const ExchangeKey& server, const Key& client_public) noexcept {
  PairKeys keys;
  if (crypto_kx_server_session_keys(keys.receive.data(), keys.transmit.data(), server.public_key.data(),
                                    server.secret.data(), client_public.data()) != 0) {
    return std::nullopt;
  }
  return keys;
}

std::optional<PairKeys> client_pair_keys(const ExchangeKey& client, const Key& server_public) noexcept {
  PairKeys keys;
  if (crypto_kx_client_session_keys(keys.receive.data(), keys.transmit.data(), client.public_key.data(),
                                    client.secret.data(), server_public.data()) != 0) {
    return std::nullopt;
  }
  return keys;
}

Signature sign_hello(std::uint32_t session, std::uint32_t server, std::uint32_t client,
                     std::span<const std::uint8_t> payload, const SigningKey& key) noexcept {
  return sign_prehashed(kHelloContext, hello_ids(session, server, client), payload, key);
}

bool hello_signature_valid(std::uint32_t session, std::uint32_t server, std::uint32_t client,
                           std::span<const std::uint8_t> payload, std::span<const std::uint8_t> signature,
                           const Key& public_key) noexcept {
  return prehashed_valid(kHelloContext, hello_ids(session, server, client), payload, signature, public_key);
}

std::array<std::uint8_t, 16> random_challenge() {
  ensure_sodium();
  std::array<std::uint8_t, 16> c{};
  randombytes_buf(c.data(), c.size());
  return c;
}

SourceRateLimiter::SourceRateLimiter(double rate, double burst, std::size_t buckets)
    : rate_(rate), burst_(std::max(burst, 1.0)), buckets_(std::max<std::size_t>(buckets, 1)) {
  ensure_sodium();
  randombytes_buf(key_.data(), key_.size());
}

bool SourceRateLimiter::allow(std::span<const std::uint8_t> source, std::int64_t now_ns) noexcept {
  if (rate_ <= 0) return true;
  static_assert(crypto_shorthash_KEYBYTES == 16 && crypto_shorthash_BYTES == 8);
  std::uint64_t h = 0;
  crypto_shorthash(reinterpret_cast<unsigned char*>(&h), source.data(), source.size(), key_.data());
  Bucket& b = buckets_[h % buckets_.size()];
  if (!b.used) {
    b = {burst_, now_ns, true};
  } else if (now_ns > b.at_ns) {
    b.tokens = std::min(burst_, b.tokens + rate_ * static_cast<double>(now_ns - b.at_ns) * 1e-9);
    b.at_ns = now_ns;
  }
  if (b.tokens < 1.0) return false;
  b.tokens -= 1.0;
  return true;
}

bool ReplayWindow::accept(std::uint64_t s) noexcept {
  if (!any_ || s > highest_) {
    // Forget the numbers the window slides past, then mark s.
    const std::uint64_t shift = any_ ? s - highest_ : kSize;
    if (shift >= kSize) {
      seen_.reset();
    } else {
      for (std::uint64_t k = highest_ + 1; k < s; ++k) seen_.reset(k % kSize);
    }
    any_ = true;
    highest_ = s;
    seen_.set(s % kSize);
    return true;
  }
  if (!fresh(s)) return false;  // seen, or too old to tell: a replay
  seen_.set(s % kSize);
  return true;
}

}  // namespace wirefit::proto
