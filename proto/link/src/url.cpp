#include "wirefit/link/url.hpp"

#include <charconv>

#include "wirefit/proto/endpoint.hpp"

namespace wirefit::link {
namespace {

// "'TEXT' WHY" (appended rather than `+`, which GCC 12 misreports under -Wrestrict).
std::string refusal(std::string_view text, std::string_view why) {
  return std::string("'").append(text).append("' ").append(why);
}

bool partition_character(char c) noexcept {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
         c == '-';
}

// DOMAIN/PARTITION (PROTOCOL.md §9); `text` is the whole address, for the message.
std::string parse_dds(std::string_view text, std::string_view rest, Url& out) {
  const std::size_t slash = rest.find('/');
  if (slash == std::string_view::npos) return refusal(text, "is not dds://DOMAIN/PARTITION");
  const std::string_view domain = rest.substr(0, slash), partition = rest.substr(slash + 1);
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(domain.data(), domain.data() + domain.size(), value);
  if (domain.empty() || ec != std::errc() || end != domain.data() + domain.size() || value > kMaxDdsDomain) {
    return refusal(text, "has no domain 0..").append(std::to_string(kMaxDdsDomain));
  }
  if (partition.empty() || partition.size() > 64) return refusal(text, "has no partition of 1..64 characters");
  for (const char c : partition) {
    if (!partition_character(c)) return refusal(text, "has a partition of other than A-Z a-z 0-9 _ . -");
  }
  out.scheme = Scheme::dds;
  out.domain = value;
  out.partition = std::string(partition);
  return {};
}

}  // namespace

const char* scheme_name(Scheme s) noexcept {
  switch (s) {
    case Scheme::udp: return "udp";
    case Scheme::dds: return "dds";
    case Scheme::mem: return "mem";
  }
  return "unknown";
}

std::string Url::text() const {
  switch (scheme) {
    case Scheme::udp: return "udp://" + host + ":" + std::to_string(port);
    case Scheme::dds: return "dds://" + std::to_string(domain) + "/" + partition;
    case Scheme::mem: return "mem://" + bus;
  }
  return {};
}

std::string parse_url(std::string_view text, Url& out, std::optional<Scheme> implied) {
  const std::size_t mark = text.find("://");
  std::optional<Scheme> scheme = implied;
  std::string_view rest = text;
  if (mark != std::string_view::npos) {
    const std::string_view name = text.substr(0, mark);
    rest = text.substr(mark + 3);
    if (name == "udp") scheme = Scheme::udp;
    else if (name == "dds") scheme = Scheme::dds;
    else if (name == "mem") scheme = Scheme::mem;
    else return refusal(text, "has an unknown scheme '").append(name).append("' (udp://, dds:// or mem://)");
  }
  if (!scheme) return refusal(text, "is not SCHEME://ADDRESS (udp://HOST:PORT, dds://DOMAIN/PARTITION or mem://NAME)");
  Url url;
  switch (*scheme) {
    case Scheme::udp: {
      proto::Endpoint e;
      if (std::string problem = proto::parse_host_port(rest, e); !problem.empty()) return problem;
      url.scheme = Scheme::udp;
      url.host = e.host;
      url.port = e.port;
      break;
    }
    case Scheme::dds:
      if (std::string problem = parse_dds(text, rest, url); !problem.empty()) return problem;
      break;
    case Scheme::mem:
      if (rest.empty()) return refusal(text, "names no bus (mem://NAME)");
      url.scheme = Scheme::mem;
      url.bus = std::string(rest);
      break;
  }
  out = std::move(url);
  return {};
}

std::string parse_url_list(std::string_view text, std::vector<Url>& out, std::optional<Scheme> implied) {
  std::vector<Url> urls;
  while (true) {
    const std::size_t comma = text.find(',');
    const std::string_view entry = text.substr(0, comma);
    if (entry.empty()) return urls.empty() && comma == std::string_view::npos ? "no address given" : "an empty address in the list";
    Url url;
    if (std::string problem = parse_url(entry, url, implied); !problem.empty()) return problem;
    urls.push_back(std::move(url));
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
  }
  out = std::move(urls);
  return {};
}

}  // namespace wirefit::link
