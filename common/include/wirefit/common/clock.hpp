#pragma once
/// @file
/// The one clock events are stamped with (a publish, a datagram heard, a
/// cookie secret made): the steady clock in nanoseconds since its epoch, 0
/// meaning never.

#include <chrono>
#include <cstdint>

namespace wirefit {

inline std::int64_t steady_ns() noexcept { return std::chrono::steady_clock::now().time_since_epoch().count(); }

/// Seconds from the stamp `ns` (steady_ns) to now.
inline double seconds_since(std::int64_t ns) noexcept { return 1e-9 * static_cast<double>(steady_ns() - ns); }

}  // namespace wirefit
