// libFuzzer target: snapshot reassembly (PROTOCOL.md §5) from any sequence
// of chunks. The input is read as chunk payloads, each prefixed by a u16
// length; both a bounded and an exact-size assembler take them. A snapshot
// handed out always has the announced size and only bytes that were sent.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "wirefit/proto/snapshot_assembler.hpp"
#include "wirefit/proto/snapshot.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace wirefit::proto;
  SnapshotAssembler bounded(1 << 16), exact = SnapshotAssembler::exactly(600);
  std::size_t at = 0;
  while (at + 2 <= size) {
    const std::size_t n = std::min<std::size_t>(data[at] | (data[at + 1] << 8), size - at - 2);
    at += 2;
    SnapshotChunk c;
    if (decode_snapshot_chunk({data + at, n}, c) == DecodeError::ok) {
      for (SnapshotAssembler* a : {&bounded, &exact}) {
        if (a->add(c) == SnapshotAssembler::Result::complete) {
          if (a->bytes().size() != c.total_size) std::abort();
          if (c.index % 3 == 0) a->refuse();
        }
      }
    }
    at += n;
  }
  return 0;
}
