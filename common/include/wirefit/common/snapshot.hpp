#pragma once
/// @file
/// Weight snapshots: the network's weights with its shape, the parameter
/// record it was trained with and the training counters. The byte format is
/// specified in proto/SNAPSHOT.md (little-endian, versioned, CRC-32 checked)
/// so that a program without this code can read one; its codec is
/// wirefit/proto/snapshot.hpp.

#include <cstdint>
#include <string_view>
#include <vector>

#include "wirefit/common/parameters.hpp"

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

/// A decoded snapshot.
struct Snapshot {
  // Shape: inputs and components per wire action; hidden units and wires are
  // in the parameter record.
  std::uint32_t state_size = 0;
  std::uint32_t action_size = 0;
  /// What it was trained with: the parameter record and the seed
  /// (for_each_recorded_parameter); exploration is never recorded and stays
  /// at its defaults. Snapshots of format versions 1 and 2 recorded fewer
  /// parameters: the rest read as their defaults (proto/SNAPSHOT.md).
  LearnerParameters parameters;
  // Counters.
  std::uint64_t snapshot_id = 0;  ///< increases with every snapshot a learner publishes
  std::uint64_t experiences = 0;
  std::uint64_t replays = 0;
  std::uint64_t divergence_resets = 0;
  /// The network inputs the weights were trained on (SignalScaling): per
  /// state component the offset and scale in use (empty: 0 and 1), and the
  /// reward scale. `scaling_fixed` is false while an online scaling still
  /// watches its first experiences (identity until then).
  bool scaling_fixed = true;
  double reward_scale = 1.0;
  std::vector<double> state_offset, state_scale;
  // Network parameters in the order of network.hpp.
  std::vector<double> weights;
  /// Algorithm::modern with a twin (clipped double Q): the second network's
  /// weights, same order and count; empty otherwise. Acting needs only `weights`.
  std::vector<double> twin_weights;

  std::uint32_t hidden() const noexcept { return static_cast<std::uint32_t>(parameters.hidden); }
  std::uint32_t wires() const noexcept { return static_cast<std::uint32_t>(parameters.wires); }
  std::uint32_t outputs() const noexcept { return wires() * (action_size + 1); }
  /// Weights a network of this shape has.
  std::uint64_t expected_weight_count() const noexcept;
  bool operator==(const Snapshot&) const = default;
};

}  // namespace wirefit
