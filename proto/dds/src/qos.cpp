#include "wirefit/dds/qos.hpp"

#include <charconv>

namespace wirefit::dds {
namespace {

Qos make() { return Qos(dds_create_qos()); }

bool partition_character(char c) noexcept {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
         c == '-';
}

}  // namespace

std::string parse_address(std::string_view text, Address& out, bool with_scheme) {
  constexpr std::string_view scheme = "dds://";
  // Appended rather than `+`, which GCC 12 misreports under -Wrestrict.
  const auto refusal = [&](std::string_view why) { return std::string("'").append(text).append("'").append(why); };
  const bool has_scheme = text.substr(0, scheme.size()) == scheme;
  if (with_scheme && !has_scheme) return refusal(" is not dds://DOMAIN/PARTITION");
  const std::string_view rest = has_scheme ? text.substr(scheme.size()) : text;
  const std::size_t slash = rest.find('/');
  if (slash == std::string_view::npos) return refusal(" is not dds://DOMAIN/PARTITION");
  const std::string_view domain = rest.substr(0, slash), partition = rest.substr(slash + 1);
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(domain.data(), domain.data() + domain.size(), value);
  if (domain.empty() || ec != std::errc() || end != domain.data() + domain.size() || value > kMaxDomain) {
    return refusal(": the domain is not 0..").append(std::to_string(kMaxDomain));
  }
  if (partition.empty() || partition.size() > 64) return refusal(": the partition is not 1..64 characters");
  for (const char c : partition) {
    if (!partition_character(c)) return refusal(": the partition may hold only A-Z a-z 0-9 _ . -");
  }
  out.domain = value;
  out.partition = std::string(partition);
  return {};
}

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
