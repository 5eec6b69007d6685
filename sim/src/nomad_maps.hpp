#pragma once
// The maps built into wirefit-sim (generated from sim/maps/*.map).
#include <string>
#include <vector>

namespace wirefit::sim {
/// The text of built-in map `name`, or nullptr.
const char* builtin_nomad_map(const std::string& name) noexcept;
std::vector<std::string> builtin_nomad_map_names();
}  // namespace wirefit::sim
