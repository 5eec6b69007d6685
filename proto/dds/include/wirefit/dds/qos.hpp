#pragma once
/// @file
/// The Cyclone DDS side of act-learn-think-C/S (proto/PROTOCOL.md §9): the
/// topics, their QoS and the `dds://DOMAIN/PARTITION` address. The sample
/// types are proto/idl/wirefit.idl, compiled by idlc (wirefit.h). Not
/// installed: a robot's build includes wirefit/client.hpp only.

#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace wirefit::dds {

/// Topic names, one per sample type (PROTOCOL.md §9).
inline constexpr const char* kHelloTopic = "wirefit_hello";
inline constexpr const char* kExperienceTopic = "wirefit_experiences";
inline constexpr const char* kSnapshotTopic = "wirefit_snapshots";
inline constexpr const char* kAnnouncementTopic = "wirefit_announcements";

/// The largest domain id whose RTPS ports fit in 16 bits with the default
/// port mapping (DDSI-RTPS 9.6.1.1: 7400 + 250 d + ... < 65536).
inline constexpr std::uint32_t kMaxDomain = 232;

/// `dds://DOMAIN/PARTITION`.
struct Address {
  std::uint32_t domain = 0;
  std::string partition;
  bool operator==(const Address&) const = default;
};

/// Parse `dds://DOMAIN/PARTITION` (DOMAIN 0..232; PARTITION 1..64 of
/// [A-Za-z0-9_.-], no wildcard); empty when it is one, otherwise why not.
std::string parse_address(std::string_view text, Address& out);

struct QosDelete {
  void operator()(dds_qos_t* q) const noexcept { dds_delete_qos(q); }
};
using Qos = std::unique_ptr<dds_qos_t, QosDelete>;

/// Snapshots: reliable, transient-local, keep-last-1 per (session, server):
/// a reader that joins late gets each server's newest snapshot at once, and
/// an old one is never queued behind a new one.
Qos snapshot_qos();
/// Experiences: best-effort, volatile, keep-last `depth` per (session,
/// client). A lost batch is what the UDP path loses too; the client's
/// numbering shows the server the gap (PROTOCOL.md §6) and retransmission is
/// the client's, not the middleware's, so a slow server never stalls a
/// robot's writer.
Qos experience_qos(int depth);
/// HELLO and announcements: reliable, transient-local, keep-last-1 per key,
/// so a server that starts after a client still hears its HELLO, and a
/// client that starts after a server still hears its announcement.
Qos latest_qos();
/// The partition of a publisher or subscriber.
Qos partition_qos(const std::string& partition);

}  // namespace wirefit::dds
