#pragma once
/// @file
/// The Cyclone DDS side of act-learn-think-C/S (proto/PROTOCOL.md §9): the
/// topic, its QoS and the `dds://DOMAIN/PARTITION` address. The sample type
/// is proto/idl/wirefit.idl, compiled by idlc (wirefit.h). Not installed: a
/// robot's build includes wirefit/client.hpp only.

#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace wirefit::dds {

/// The one topic: datagrams of the protocol, to a peer or to every peer.
inline constexpr const char* kDatagramTopic = "wirefit_datagrams";

struct QosDelete {
  void operator()(dds_qos_t* q) const noexcept { dds_delete_qos(q); }
};
using Qos = std::unique_ptr<dds_qos_t, QosDelete>;

/// Datagrams: best-effort, volatile, keep-last `depth` per destination, and
/// never delivered back to the participant that wrote them. Loss is the
/// protocol's to handle, as over UDP (the client's numbering and resend,
/// PROTOCOL.md §6), so a slow or dead peer never stalls a writer, and what
/// was written before a peer existed is not replayed to it.
Qos datagram_qos(int depth);
/// The partition of a publisher or subscriber.
Qos partition_qos(const std::string& partition);

}  // namespace wirefit::dds
