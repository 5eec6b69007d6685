#pragma once
/// @file
/// The parameter record (wirefit::for_each_recorded_parameter) as JSON, under
/// the record's names: the "parameters" of wirefit-sim's summary and the
/// fields of `wirefit-inspect --info`.

#include <nlohmann/json.hpp>
#include <type_traits>

#include "wirefit/common/parameters.hpp"

namespace wirefit {

/// Adds every recorded parameter of `p` to the object `j` (the derivative
/// mode by its name, flags as booleans).
inline void add_parameter_record(nlohmann::json& j, const LearnerParameters& p) {
  for_each_recorded_parameter(
      [&](const char* name, const auto& field) {
        if constexpr (std::is_same_v<std::decay_t<decltype(field)>, DerivativeMode>) {
          j[name] = derivative_mode_name(field);
        } else {
          j[name] = field;
        }
      },
      p);
}

/// The record of `p` as a JSON object of its own.
inline nlohmann::json parameter_record_json(const LearnerParameters& p) {
  nlohmann::json j = nlohmann::json::object();
  add_parameter_record(j, p);
  return j;
}

}  // namespace wirefit
