#include "wirefit/server/usable_memory.hpp"

#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <string>

namespace wirefit::server {

namespace {

// A limit file's value: a byte count, or nullopt for "max", nonsense or a missing file. v1 writes
// its unlimited value as the largest page-aligned signed 64-bit number; anything from 2^62 up is
// taken as no limit.
std::optional<std::size_t> read_limit(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string text;
  if (!(in >> text) || text == "max") return std::nullopt;
  try {
    std::size_t used = 0;
    const unsigned long long value = std::stoull(text, &used);
    if (used != text.size() || value >= (1ULL << 62)) return std::nullopt;
    return static_cast<std::size_t>(value);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

// The lowest limit in `file_name` of `group` (a path below `mount`) and its parents.
std::optional<std::size_t> lowest_up(const std::filesystem::path& mount, std::filesystem::path group,
                                     const char* file_name) {
  std::optional<std::size_t> lowest;
  group = group.relative_path();
  while (true) {
    if (const auto limit = read_limit(mount / group / file_name)) lowest = std::min(lowest.value_or(*limit), *limit);
    if (group.empty()) return lowest;
    group = group.parent_path();
  }
}

}  // namespace

std::optional<std::size_t> cgroup_memory_limit(const std::filesystem::path& cgroup_root,
                                               const std::filesystem::path& self_cgroup) {
  std::ifstream in(self_cgroup);
  std::optional<std::size_t> lowest;
  const auto take = [&](std::optional<std::size_t> limit) {
    if (limit) lowest = std::min(lowest.value_or(*limit), *limit);
  };
  std::string line;
  while (std::getline(in, line)) {
    // "ID:CONTROLLERS:PATH"; v2's line is "0::PATH".
    const auto first = line.find(':'), second = line.find(':', first + 1);
    if (first == std::string::npos || second == std::string::npos) continue;
    const std::string controllers = line.substr(first + 1, second - first - 1);
    const std::filesystem::path group = line.substr(second + 1);
    if (controllers.empty()) {
      take(lowest_up(cgroup_root, group, "memory.max"));
      take(lowest_up(cgroup_root / "unified", group, "memory.max"));  // hybrid layouts
      continue;
    }
    std::size_t at = 0;
    while (at <= controllers.size()) {
      const std::size_t end = std::min(controllers.find(',', at), controllers.size());
      if (controllers.compare(at, end - at, "memory") == 0) {
        take(lowest_up(cgroup_root / "memory", group, "memory.limit_in_bytes"));
      }
      at = end + 1;
    }
  }
  return lowest;
}

std::size_t usable_memory() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  const std::size_t machine =
      pages > 0 && page > 0 ? static_cast<std::size_t>(pages) * static_cast<std::size_t>(page) : std::size_t{8} << 30;
  const auto limit = cgroup_memory_limit();
  return limit ? std::min(machine, *limit) : machine;
}

}  // namespace wirefit::server
