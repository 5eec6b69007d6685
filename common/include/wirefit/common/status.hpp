#pragma once
/// @file
/// The one error contract of the learning core: every call that can fail on
/// user input returns a Status, and a call that returns anything but ok has
/// changed nothing.

#include <cstdint>
#include <string_view>

namespace wirefit {

/// Outcome of a learning-core call. Values are stable (they appear in logs,
/// metrics and the wire protocol); add new ones at the end only.
enum class Status : std::uint8_t {
  ok = 0,
  wrong_size = 1,       ///< a vector has the wrong number of components
  not_finite = 2,       ///< a component is NaN or infinite
  out_of_limits = 3,    ///< a component is outside its configured sanity limits (§6.7.1)
  action_out_of_range = 4,  ///< an action component is outside [-1, 1], which the WFNN cannot represent
  invalid_data = 5,     ///< the experience is flagged invalid: act on it, never learn from it (§5.1)
  irrelevant = 6,       ///< the transition is flagged irrelevant: not learned across (§5.1)
  buffer_empty = 7,     ///< think was asked to replay with no experience stored
  bad_parameter = 8,    ///< a parameter is outside its valid range
};

/// Number of distinct Status values (for per-reason counters).
inline constexpr int status_count = 9;

/// Short, stable, machine-friendly name of a status (used as a metrics label).
constexpr std::string_view to_string(Status s) noexcept {
  switch (s) {
    case Status::ok: return "ok";
    case Status::wrong_size: return "wrong_size";
    case Status::not_finite: return "not_finite";
    case Status::out_of_limits: return "out_of_limits";
    case Status::action_out_of_range: return "action_out_of_range";
    case Status::invalid_data: return "invalid_data";
    case Status::irrelevant: return "irrelevant";
    case Status::buffer_empty: return "buffer_empty";
    case Status::bad_parameter: return "bad_parameter";
  }
  return "unknown";
}

}  // namespace wirefit
