// libFuzzer target: the datagram decoder and every payload decoder, as a
// receiver runs them (PROTOCOL.md §3, §4, §8). Whatever the bytes, decoding
// never reads outside them and a datagram it accepts re-encodes to itself.
// Odd first bytes take the input as it is; even ones have its tag (under the
// target's key) and CRC made right first, so that mutations reach the
// payload decoders instead of stopping at the checksum.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "wirefit/proto/byte_io.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace {
const wirefit::proto::Key kKey = [] {
  wirefit::proto::Key k{};
  for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<std::uint8_t>(i);
  return k;
}();
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* raw, std::size_t size) {
  using namespace wirefit::proto;
  std::vector<std::uint8_t> input(raw, raw + size);
  if (size >= kOverhead && raw[0] % 2 == 0) {
    const std::size_t end = size - kTrailerSize;
    if ((input[7] & kAuthenticated) != 0 && end >= kHeaderSize + kTagSize) {
      // The bytes after the header taken as a plaintext payload, sealed under the target's key.
      const std::span<std::uint8_t> bytes(input);
      const Tag tag = seal_payload(bytes.subspan(kHeaderSize, end - kTagSize - kHeaderSize), bytes.first(kHeaderSize), kKey);
      std::copy(tag.begin(), tag.end(), input.begin() + static_cast<std::ptrdiff_t>(end - kTagSize));
    }
    const std::uint32_t crc = wirefit::crc32_of(std::span(input).first(end));
    for (int i = 0; i < 4; ++i) input[end + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(crc >> (8 * i));
  }
  const std::uint8_t* data = input.data();
  DatagramView d;
  if (decode_datagram(input, d) != DecodeError::ok) return 0;
  std::vector<std::uint8_t> plain(kMaxDatagram);
  DatagramView unkeyed = d;
  static_cast<void>(unseal(unkeyed, nullptr, plain));
  const DecodeError opened = unseal(d, &kKey, plain);
  if (d.authenticated() && opened != DecodeError::ok) return 0;  // a receiver reads nothing of it
  std::vector<std::uint8_t> again;
  // A datagram accepted re-encodes to itself: untagged as it is, sealed from its opened payload.
  encode_datagram(d.header, d.payload, again, d.authenticated() ? &kKey : nullptr);
  if (again.size() != size || !std::equal(again.begin(), again.end(), data)) std::abort();
  switch (d.header.type) {
    case MessageType::hello: {
      Hello h;
      if (decode_hello(d.payload, h) == DecodeError::ok) {
        std::vector<std::uint8_t> p;
        encode_hello(h, p);
        if (p.size() != d.payload.size()) std::abort();
        static_cast<void>(same_learner(h, h));
      }
      break;
    }
    case MessageType::experience_batch: {
      ExperienceBatchView batch;
      if (batch.decode(d.payload) == DecodeError::ok) {
        wirefit::ExperienceRecord record(batch.state_size(), batch.action_size());
        for (std::size_t i = 0; i < batch.count(); ++i) {
          batch.read(i, record);
          if (batch.record(i).size() != experience_record_size(batch.state_size(), batch.action_size())) std::abort();
        }
      }
      break;
    }
    case MessageType::snapshot_chunk: {
      SnapshotChunk c;
      static_cast<void>(decode_snapshot_chunk(d.payload, c));
      break;
    }
    case MessageType::heartbeat: {
      Heartbeat hb;
      static_cast<void>(decode_heartbeat(d.payload, hb));
      break;
    }
    case MessageType::cookie: {
      CookieAnswer c;
      if (decode_cookie(d.payload, c) == DecodeError::ok && d.payload.size() != kCookiePayloadSize) std::abort();
      break;
    }
  }
  return 0;
}
