#pragma once
/// @file
/// Reassembles a snapshot from SNAPSHOT_CHUNK messages that may be lost,
/// duplicated or reordered (PROTOCOL.md §5). Only a complete set of chunks of
/// one snapshot id is ever handed out, and the caller still checks the
/// whole snapshot (its own CRC, its shape) before applying it.

#include <cstdint>
#include <span>
#include <vector>

#include "wirefit/proto/datagram.hpp"

namespace wirefit::proto {

class SnapshotAssembler {
 public:
  enum class Result : std::uint8_t {
    incomplete,    ///< stored; more chunks needed
    complete,      ///< this chunk completed the snapshot: bytes() holds it
    duplicate,     ///< a chunk already held (or of the snapshot just completed)
    stale,         ///< an older snapshot than the one being assembled or last completed
    inconsistent,  ///< disagrees with earlier chunks of the same id (size, count, length)
    too_large,     ///< the snapshot would exceed the configured limit
    wrong_size,    ///< an exact-size assembler: the snapshot is not of the one size it accepts
  };

  /// Accepts snapshots of up to `max_total_size` bytes.
  explicit SnapshotAssembler(std::size_t max_total_size = 64u << 20) : max_total_(max_total_size) {}

  /// Accepts only snapshots of exactly `total_size` bytes: a client knows the
  /// size its own network's snapshot has, so chunks announcing any other
  /// cannot make it allocate or abandon the snapshot it is assembling. The
  /// buffer is allocated here, once.
  static SnapshotAssembler exactly(std::size_t total_size) {
    SnapshotAssembler a(total_size);
    a.exact_ = true;
    a.buffer_.reserve(total_size);
    return a;
  }

  Result add(const SnapshotChunk& chunk);
  /// The snapshot just completed was not used (its signature, CRC or shape
  /// was wrong): forget it, so that its id does not make the snapshots that
  /// follow it stale. Ids compare again with the last snapshot kept.
  void refuse() noexcept;
  /// The completed snapshot (valid after `complete`, until the next add).
  std::span<const std::uint8_t> bytes() const noexcept { return buffer_; }
  std::uint64_t current_id() const noexcept { return id_; }

  struct Counters {
    std::uint64_t chunks = 0, completed = 0, abandoned = 0, duplicates = 0, stale = 0,
                  inconsistent = 0, too_large = 0, wrong_size = 0, refused = 0;
  };
  const Counters& counters() const noexcept { return counters_; }

 private:
  void start(const SnapshotChunk& chunk);
  std::size_t max_total_;
  bool exact_ = false;       // only snapshots of max_total_ bytes
  bool active_ = false;      // assembling id_
  bool done_ = false;        // id_ completed
  std::uint64_t id_ = 0;
  bool kept_ = false, kept_before_ = false;      // a snapshot was completed and kept (before the last)
  bool just_completed_ = false;                   // the last add completed a snapshot
  std::uint64_t kept_id_ = 0, kept_id_before_ = 0;
  std::uint32_t total_ = 0;
  std::uint16_t count_ = 0, received_ = 0;
  std::size_t chunk_bytes_ = 0;  // size of every chunk but the last
  std::vector<std::uint8_t> buffer_;
  std::vector<bool> have_;
  Counters counters_;
};

}  // namespace wirefit::proto
