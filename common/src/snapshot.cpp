#include "wirefit/common/snapshot.hpp"

#include "wirefit/common/network.hpp"

namespace wirefit {

std::string_view to_string(SnapshotError error) noexcept {
  switch (error) {
    case SnapshotError::ok: return "ok";
    case SnapshotError::truncated: return "truncated";
    case SnapshotError::bad_magic: return "bad_magic";
    case SnapshotError::unsupported_version: return "unsupported_version";
    case SnapshotError::length_mismatch: return "length_mismatch";
    case SnapshotError::checksum_mismatch: return "checksum_mismatch";
    case SnapshotError::malformed: return "malformed";
    case SnapshotError::wrong_shape: return "wrong_shape";
    case SnapshotError::io_error: return "io_error";
  }
  return "unknown";
}

std::uint64_t Snapshot::expected_weight_count() const noexcept {
  const std::uint64_t h = hidden(), i = state_size, o = outputs();
  if (parameters.algorithm == Algorithm::modern && parameters.modern.hidden2 > 0) {
    const std::uint64_t h2 = static_cast<std::uint64_t>(parameters.modern.hidden2);
    return h * i + h + h2 * h + h2 + o * h2 + o;  // network.hpp's two hidden layers
  }
  return h * i + h + o * h + o;
}

}  // namespace wirefit
