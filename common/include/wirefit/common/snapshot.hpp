#pragma once
/// @file
/// Weight snapshots: the network's weights with its shape, the parameters it
/// was trained with and the training counters. The byte format is specified
/// in proto/SNAPSHOT.md (little-endian, versioned, CRC-32 checked) so that a
/// program without this code can read one.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace wirefit {

/// Why a snapshot was refused. Every class of damage has its own value.
enum class SnapshotError : std::uint8_t {
  ok = 0,
  truncated = 1,            ///< fewer bytes than the header or its declared length
  bad_magic = 2,            ///< not a wirefit snapshot
  unsupported_version = 3,  ///< a format version this build does not read
  length_mismatch = 4,      ///< more bytes than the header declares
  checksum_mismatch = 5,    ///< CRC-32 does not match: the bytes are corrupted
  malformed = 6,            ///< fields inconsistent (sizes, weight count, non-finite values)
  wrong_shape = 7,          ///< valid, but not the shape of the network it is loaded into
  io_error = 8,             ///< the file could not be read or written
};

std::string_view to_string(SnapshotError error) noexcept;

/// Current format version written by `encode_snapshot`; version 1 is still read.
inline constexpr std::uint32_t snapshot_format_version = 2;

/// A decoded snapshot.
struct Snapshot {
  // Shape.
  std::uint32_t state_size = 0;   ///< network inputs
  std::uint32_t action_size = 0;  ///< components per wire action
  std::uint32_t hidden = 0;
  std::uint32_t wires = 0;
  // Parameters it was trained with.
  double advantage_k = 0.0;
  double gamma = 0.0;
  double alpha = 0.0;
  double smoothing = 0.0;
  double epsilon = 0.0;
  std::uint32_t thinks = 0;
  std::uint8_t reward_transform = 0;
  std::uint8_t derivatives = 0;   ///< DerivativeMode
  std::uint8_t fast_tanh = 0;
  double wire_bound = 0.0;             ///< bounded targets (0: unbounded; version 1 snapshots)
  std::uint8_t train_newest = 0;       ///< 1: each new experience trained once when stored
  std::uint8_t rate_counts_bias = 0;   ///< 1: the bias counts in the rate's fan-in
  std::uint64_t seed = 0;
  // Counters.
  std::uint64_t snapshot_id = 0;  ///< increases with every snapshot a learner publishes
  std::uint64_t experiences = 0;
  std::uint64_t replays = 0;
  std::uint64_t divergence_resets = 0;
  // Network parameters in the order of network.hpp.
  std::vector<double> weights;

  std::uint32_t outputs() const noexcept { return wires * (action_size + 1); }
  /// Weights a network of this shape has.
  std::uint64_t expected_weight_count() const noexcept;
  bool operator==(const Snapshot&) const = default;
};

/// Serialise (always succeeds for a snapshot whose weights match its shape).
std::vector<std::uint8_t> encode_snapshot(const Snapshot& snapshot);

/// The size `encode_snapshot` gives a snapshot of `weights` weights.
std::size_t encoded_snapshot_size(std::size_t weights) noexcept;

/// Parse and check bytes; on any error `out` is unchanged.
SnapshotError decode_snapshot(std::span<const std::uint8_t> bytes, Snapshot& out);

/// Write atomically: a temporary file in the same directory, fsync, rename.
SnapshotError save_snapshot(const std::string& path, const Snapshot& snapshot);

/// Read and decode a file; on any error `out` is unchanged.
SnapshotError load_snapshot(const std::string& path, Snapshot& out);

}  // namespace wirefit
