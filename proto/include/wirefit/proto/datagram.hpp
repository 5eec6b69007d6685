#pragma once
/// @file
/// The UDP wire format of act-learn-think-C/S (§5.3), specified normatively
/// in proto/PROTOCOL.md. Every datagram is a 28-byte little-endian header,
/// a payload, and a zlib CRC-32 over both. A datagram that fails any check
/// is refused with the reason, never half-used. Decoding allocates nothing.

#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>
#include <vector>

#include "wirefit/common/experience.hpp"
#include "wirefit/common/experience_queue.hpp"
#include "wirefit/common/parameters.hpp"
#include "wirefit/proto/auth.hpp"
#include "wirefit/proto/decode_error.hpp"
#include "wirefit/proto/parameter_record.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit::proto {

inline constexpr std::uint32_t kMagic = 0x47444657;  ///< "WFDG" in byte order
inline constexpr std::uint16_t kVersion = 10;
inline constexpr std::size_t kHeaderSize = 28;
inline constexpr std::size_t kTrailerSize = 4;       ///< the CRC-32
inline constexpr std::size_t kOverhead = kHeaderSize + kTrailerSize;
inline constexpr std::size_t kMaxDatagram = 65507;   ///< the largest UDP payload over IPv4
/// Header flag: a 16-byte tag (auth.hpp) follows the payload (PROTOCOL.md §8).
inline constexpr std::uint8_t kAuthenticated = 0x01;

enum class MessageType : std::uint8_t {
  hello = 1,             ///< a session's shape and parameter digest
  experience_batch = 2,  ///< client -> server: one or more experiences
  snapshot_chunk = 3,    ///< server -> client: one piece of a weight snapshot
  heartbeat = 4,         ///< either way: liveness and progress
  cookie = 5,            ///< server -> client: prove you receive at your address (PROTOCOL.md §8)
};

struct Header {
  MessageType type = MessageType::heartbeat;
  std::uint8_t flags = 0;      ///< kAuthenticated or 0; the other bits are reserved
  std::uint32_t session = 0;   ///< the learning session (one learner, one replay buffer)
  std::uint32_t sender = 0;    ///< the client or server that sent it
  std::uint64_t sequence = 0;  ///< per sender, increasing by one per datagram
  std::uint16_t version = kVersion;
};

/// A checked datagram: its header and a view of its payload (as received: sealed, that is
/// encrypted, when the kAuthenticated flag is set, until unseal() opens it).
struct DatagramView {
  Header header;
  std::span<const std::uint8_t> payload;
  std::span<const std::uint8_t> head;  ///< the header's bytes: the seal's associated data and nonce
  std::span<const std::uint8_t> tag;   ///< empty unless the kAuthenticated flag is set
  bool authenticated() const noexcept { return !tag.empty(); }
};

/// Append header, payload, and the CRC to `out` (cleared first); with `key`,
/// the payload sealed under it and the tag (the kAuthenticated flag is then
/// set; PROTOCOL.md §8). Reuses `out`'s capacity.
void encode_datagram(const Header& header, std::span<const std::uint8_t> payload,
                     std::vector<std::uint8_t>& out, const Key* key = nullptr);

/// encode_datagram for a message of this version, sealed under `key` when one is given.
inline void encode_message(MessageType type, std::uint32_t session, std::uint32_t sender,
                           std::uint64_t sequence, std::span<const std::uint8_t> payload,
                           std::vector<std::uint8_t>& out, const Key* key = nullptr) {
  Header h;
  h.type = type;
  h.session = session;
  h.sender = sender;
  h.sequence = sequence;
  encode_datagram(h, payload, out, key);
}

/// PROTOCOL.md §8: whether a checked datagram may be used by a receiver with this key for its
/// session (nullptr: the receiver runs without keys, and takes untagged datagrams only), and its
/// payload opened: on `ok` a sealed payload is decrypted into `plain` (at least kMaxDatagram
/// bytes, the receiver's own) and `datagram.payload` views the plaintext there. `ok`,
/// `unauthenticated` or `bad_tag`; on a refusal nothing is decrypted and the view is unchanged.
DecodeError unseal(DatagramView& datagram, const Key* key, std::span<std::uint8_t> plain) noexcept;

/// Check a datagram in the order of PROTOCOL.md §3 and expose its parts.
DecodeError decode_datagram(std::span<const std::uint8_t> datagram, DatagramView& out,
                            std::size_t max_size = kMaxDatagram) noexcept;

// ---- HELLO -------------------------------------------------------------
/// A session's shape and the learner parameters its server trains with
/// (PROTOCOL.md §4). Exploration is the client's own and is not sent.
struct Hello {
  std::uint32_t state_size = 0, action_size = 0;
  std::uint8_t role = 0;               ///< 0 client, 1 server
  LearnerParameters parameters;        ///< the seed and the parameter record (for_each_recorded_parameter)
  /// CRC-32 of the encoded parameter block (everything but the seed: robots
  /// of one fleet explore with their own seeds); set by encode_hello, checked by decode_hello.
  std::uint32_t parameter_digest = 0;
  /// A client's echo of the server's COOKIE (zeros: none yet); a server sends zeros.
  std::array<std::uint8_t, 16> cookie{};
  /// PROTOCOL.md §8, the restart handshake: the sender's X25519 public key
  /// (zeros: no pairwise key: a client that pins no server key, a server
  /// that does not sign).
  Key exchange_key{};
  /// A client's fresh challenge; a server echoes the one it answers.
  std::array<std::uint8_t, 16> challenge{};
  /// A signing server's signature (proto::sign_hello) over the payload
  /// before it; zeros from clients and servers that do not sign.
  Signature signature{};
};
/// Offsets in a HELLO payload of the fields a client fills in per server (PROTOCOL.md §4).
inline constexpr std::size_t kHelloCookieOffset = 17 + parameter_record_size() + 4;
inline constexpr std::size_t kHelloExchangeKeyOffset = kHelloCookieOffset + 16;
inline constexpr std::size_t kHelloChallengeOffset = kHelloExchangeKeyOffset + 32;
/// Bytes of a HELLO payload that its signature covers: everything before the signature.
inline constexpr std::size_t kHelloSignedSize = kHelloChallengeOffset + 16;
/// A HELLO's bytes (337) without a fixed scaling's state block, which adds 16 per state component.
inline constexpr std::size_t kHelloSize = kHelloSignedSize + kSignatureSize;
/// A HELLO's bytes for a learner with `p` and `state_size` components.
constexpr std::size_t hello_size(const LearnerParameters& p, std::size_t state_size) noexcept {
  return kHelloSize + (p.scaling.mode == ScalingMode::fixed ? 16 * state_size : 0);
}
void encode_hello(const Hello& hello, std::vector<std::uint8_t>& out);
/// Whether two HELLOs describe one learner: the same sizes and parameter
/// block, except the replay capacity, which a server may cap (PROTOCOL.md §4).
bool same_learner(const Hello& a, const Hello& b);
/// Checks the size, the digest, non-zero sizes and LearnerParameters::validate.
/// Allocates only for a fixed scaling's state block (16 bytes per component,
/// within the datagram).
DecodeError decode_hello(std::span<const std::uint8_t> payload, Hello& out) noexcept;

// ---- EXPERIENCE_BATCH --------------------------------------------------
inline constexpr std::uint8_t kTerminal = 1, kInvalid = 2, kIrrelevant = 4;
/// Bytes of one experience record for these sizes.
constexpr std::size_t experience_record_size(std::size_t state, std::size_t action) noexcept {
  return 1 + 8 + 8 * (2 * state + action);
}
inline constexpr std::size_t kBatchHeaderSize = 14;

/// Append one experience record (the EXPERIENCE_BATCH record layout, also
/// used by the server's experience log). A terminal experience's next state
/// may be empty and is written as zeros.
void append_experience_record(std::vector<std::uint8_t>& out, std::size_t state_size,
                              std::size_t action_size, const ExperienceView& e);
/// Read a record of `experience_record_size(S, A)` bytes into `out` (sized
/// for S and A), flags included. Returns false if it is short or a flag bit is unknown.
bool read_experience_record(std::span<const std::uint8_t> record, ExperienceRecord& out) noexcept;

/// Builds an EXPERIENCE_BATCH payload in a caller-owned buffer.
class ExperienceBatchWriter {
 public:
  /// Start a batch for these sizes in `out` (cleared; capacity reused) whose
  /// first experience is the sender's experience number `first` (from 0).
  void begin(std::vector<std::uint8_t>& out, std::uint16_t state_size, std::uint16_t action_size,
             std::uint64_t first = 0);
  /// Append one experience (sizes are the caller's to check; a terminal
  /// experience's next state may be empty and is sent as zeros).
  void add(const ExperienceView& e);
  /// Append records already in the record layout (`append_experience_record`), `n` of them.
  void add_encoded(std::span<const std::uint8_t> records, std::uint16_t n);
  std::uint16_t count() const noexcept { return count_; }

 private:
  std::vector<std::uint8_t>* out_ = nullptr;
  std::uint16_t state_ = 0, action_ = 0, count_ = 0;
};

/// A checked EXPERIENCE_BATCH payload.
class ExperienceBatchView {
 public:
  DecodeError decode(std::span<const std::uint8_t> payload) noexcept;
  std::uint16_t state_size() const noexcept { return state_; }
  std::uint16_t action_size() const noexcept { return action_; }
  std::uint16_t count() const noexcept { return count_; }
  /// The sender's number of the batch's first experience; experience i is `first() + i`.
  std::uint64_t first() const noexcept { return first_; }
  /// Copy experience i into `out` (sized for this batch's state and action sizes).
  void read(std::size_t i, ExperienceRecord& out) const noexcept;
  /// Experience i's bytes, in the record layout (`append_experience_record`).
  std::span<const std::uint8_t> record(std::size_t i) const noexcept;

 private:
  std::span<const std::uint8_t> payload_;
  std::uint16_t state_ = 0, action_ = 0, count_ = 0;
  std::uint64_t first_ = 0;
};

// ---- SNAPSHOT_CHUNK ----------------------------------------------------
inline constexpr std::size_t kChunkHeaderSize = 16;
struct SnapshotChunk {
  std::uint64_t snapshot_id = 0;
  std::uint32_t total_size = 0;  ///< bytes of the whole encoded snapshot
  std::uint16_t index = 0, count = 0;
  std::span<const std::uint8_t> bytes;
};
void encode_snapshot_chunk(const SnapshotChunk& chunk, std::vector<std::uint8_t>& out);
DecodeError decode_snapshot_chunk(std::span<const std::uint8_t> payload, SnapshotChunk& out) noexcept;
/// Split an encoded snapshot into chunk views of at most `chunk_bytes` (at most 65535 chunks).
std::vector<SnapshotChunk> split_snapshot(std::span<const std::uint8_t> snapshot, std::uint64_t id,
                                          std::size_t chunk_bytes);

// ---- COOKIE ------------------------------------------------------------
inline constexpr std::size_t kCookieSize = 16;
using Cookie = std::array<std::uint8_t, kCookieSize>;
using Challenge = std::array<std::uint8_t, 16>;
/// A server's COOKIE (PROTOCOL.md §4, §8): the cookie to echo, and the challenge of the HELLO it
/// answers, so that a client takes only answers to its own HELLOs.
struct CookieAnswer {
  Cookie cookie{};
  Challenge challenge{};
};
inline constexpr std::size_t kCookiePayloadSize = kCookieSize + 16;
void encode_cookie(const CookieAnswer& answer, std::vector<std::uint8_t>& out);
/// Exactly kCookiePayloadSize bytes; anything else is malformed.
DecodeError decode_cookie(std::span<const std::uint8_t> payload, CookieAnswer& out) noexcept;

// ---- HEARTBEAT ---------------------------------------------------------
struct Heartbeat {
  std::uint64_t time_ns = 0;        ///< sender's steady clock
  /// Client: experiences it has numbered (sent). Server: the snapshot `snapshot_id` covers this
  /// client's experiences numbered below this (the training acknowledgement).
  std::uint64_t experiences = 0;
  std::uint64_t snapshot_id = 0;    ///< newest snapshot the sender has (applied or published)
  /// Server: this client's experiences numbered below this are all kept (on disk, fsynced, when it
  /// has a data directory; PROTOCOL.md §6). Client: the lowest number it can still send (its resend
  /// buffer's oldest), below which a server stops waiting for what it is missing.
  std::uint64_t durable = 0;
  /// Server: the quality figure of the session's weights last published (PROTOCOL.md §4: RMS
  /// advantage-learning error over the newest 256 experiences; lower is better). NaN: unknown
  /// (and always from a client).
  double quality = std::numeric_limits<double>::quiet_NaN();
};
inline constexpr std::size_t kHeartbeatSize = 40;
void encode_heartbeat(const Heartbeat& heartbeat, std::vector<std::uint8_t>& out);
DecodeError decode_heartbeat(std::span<const std::uint8_t> payload, Heartbeat& out) noexcept;

}  // namespace wirefit::proto
