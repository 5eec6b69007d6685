// libFuzzer target: the snapshot decoder (SNAPSHOT.md). Whatever the bytes,
// it refuses or yields a snapshot that re-encodes to exactly those bytes
// (version 4) or, read from an earlier version, to a snapshot equal to it.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "wirefit/common/snapshot.hpp"
#include "wirefit/proto/snapshot.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  wirefit::Snapshot s;
  if (wirefit::decode_snapshot({data, size}, s) != wirefit::SnapshotError::ok) return 0;
  const std::vector<std::uint8_t> again = wirefit::encode_snapshot(s);
  if (data[8] == wirefit::snapshot_format_version) {
    if (again.size() != size || !std::equal(again.begin(), again.end(), data)) std::abort();
  } else {
    wirefit::Snapshot back;
    if (wirefit::decode_snapshot(again, back) != wirefit::SnapshotError::ok || !(back == s)) std::abort();
  }
  return 0;
}
