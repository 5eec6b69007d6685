#pragma once
/// @file
/// The memory this server may use (ServerOptions::memory's default is half of it): the machine's,
/// or less when its control group has a limit, as a container or a systemd unit's MemoryMax sets.

#include <cstddef>
#include <filesystem>
#include <optional>

namespace wirefit::server {

/// The tightest memory limit on this process's control group or any of its parents, in bytes:
/// cgroup v2's `memory.max` or v1's `memory.limit_in_bytes`, found from `self_cgroup` (the format
/// of /proc/self/cgroup) under `cgroup_root` (where the hierarchies are mounted). nullopt when
/// there is none ("max", or v1's unlimited value, or nothing readable).
std::optional<std::size_t> cgroup_memory_limit(const std::filesystem::path& cgroup_root = "/sys/fs/cgroup",
                                               const std::filesystem::path& self_cgroup = "/proc/self/cgroup");

/// The machine's physical memory, or the cgroup limit when that is lower.
std::size_t usable_memory();

}  // namespace wirefit::server
