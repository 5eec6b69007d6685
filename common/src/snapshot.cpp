#include "wirefit/common/snapshot.hpp"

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
  return h * i + h + o * h + o;
}

}  // namespace wirefit
