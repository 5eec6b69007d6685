#include "wirefit/dds/qos.hpp"

namespace wirefit::dds {
namespace {

Qos make() { return Qos(dds_create_qos()); }

}  // namespace

Qos datagram_qos(int depth) {
  Qos q = make();
  dds_qset_reliability(q.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, depth < 1 ? 1 : depth);
  dds_qset_ignorelocal(q.get(), DDS_IGNORELOCAL_PARTICIPANT);
  return q;
}

Qos partition_qos(const std::string& partition) {
  Qos q = make();
  dds_qset_partition1(q.get(), partition.c_str());
  return q;
}

}  // namespace wirefit::dds
