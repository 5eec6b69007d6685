#pragma once
/// @file
/// The parameter record (wirefit::for_each_recorded_parameter) as JSON, under
/// the record's names: the "parameters" of wirefit-sim's summary and the
/// fields of `wirefit-inspect --info`.

#include <nlohmann/json.hpp>
#include <type_traits>

#include "wirefit/common/parameters.hpp"
#include "wirefit/common/snapshot.hpp"

namespace wirefit {

/// Adds every recorded parameter of `p` to the object `j` (modes by their
/// names, flags as booleans).
inline void add_parameter_record(nlohmann::json& j, const LearnerParameters& p) {
  for_each_recorded_parameter(
      [&](const char* name, const auto& field) {
        if constexpr (std::is_enum_v<std::decay_t<decltype(field)>>) {
          j[name] = mode_name(field);
        } else {
          j[name] = field;
        }
      },
      p);
  if (p.scaling.mode == ScalingMode::fixed) {
    j["state_offset"] = p.scaling.state_offset;
    j["state_scale"] = p.scaling.state_scale;
  }
}

/// The record of `p` as a JSON object of its own.
inline nlohmann::json parameter_record_json(const LearnerParameters& p) {
  nlohmann::json j = nlohmann::json::object();
  add_parameter_record(j, p);
  return j;
}

/// The scaling a snapshot's weights were trained on (SignalScaling): whether
/// it is fixed yet, the reward scale, and per state component the offset and
/// scale (0 and 1 when the snapshot has none).
inline nlohmann::json scaling_in_use_json(const Snapshot& s) {
  std::vector<double> offset = s.state_offset, scale = s.state_scale;
  offset.resize(s.state_size, 0.0);
  scale.resize(s.state_size, 1.0);
  return {{"fixed", s.scaling_fixed}, {"reward_scale", s.reward_scale}, {"state_offset", offset},
          {"state_scale", scale}};
}

}  // namespace wirefit
