#include "wirefit/proto/parameter_record.hpp"

#include <climits>
#include <cmath>
#include <type_traits>
#include <vector>

namespace wirefit::proto {
void write_parameter_record(ByteWriter& w, const LearnerParameters& p) {
  for_each_recorded_parameter(
      [&](const char*, const auto& field) {
        using T = std::decay_t<decltype(field)>;
        if constexpr (std::is_same_v<T, double>) w.f64(field);
        else if constexpr (std::is_same_v<T, bool>) w.u8(field ? 1 : 0);
        else if constexpr (std::is_enum_v<T>) w.u8(static_cast<std::uint8_t>(field));
        else w.u32(static_cast<std::uint32_t>(field));
      },
      p);
}

bool read_parameter_record(ByteReader& r, LearnerParameters& out, std::size_t fields) noexcept {
  LearnerParameters p = out;
  bool ok = true;
  std::size_t i = 0;
  for_each_recorded_parameter(
      [&](const char*, auto& field) {
        using T = std::decay_t<decltype(field)>;
        if (i++ >= fields) return;
        if constexpr (std::is_same_v<T, double>) {
          field = r.f64();
          ok = ok && std::isfinite(field);
        } else if constexpr (std::is_same_v<T, bool>) {
          const std::uint8_t b = r.u8();
          ok = ok && b <= 1;
          field = b == 1;
        } else if constexpr (std::is_enum_v<T>) {
          const std::uint8_t b = r.u8();
          ok = ok && b < mode_count(T{});
          field = static_cast<T>(b);
        } else if constexpr (std::is_same_v<T, int>) {
          const std::uint32_t v = r.u32();
          ok = ok && v <= static_cast<std::uint32_t>(INT_MAX);
          field = static_cast<int>(v);
        } else {
          field = r.u32();
        }
      },
      p);
  if (!ok || !r.ok()) return false;
  out = p;
  return true;
}

void write_state_scaling(ByteWriter& w, const LearnerParameters& p) {
  if (p.scaling.mode != ScalingMode::fixed) return;
  for (const double v : p.scaling.state_offset) w.f64(v);
  for (const double v : p.scaling.state_scale) w.f64(v);
}

bool read_state_scaling(ByteReader& r, std::size_t state_size, LearnerParameters& p) {
  if (p.scaling.mode != ScalingMode::fixed) return true;
  if (r.remaining() / 16 < state_size) return false;  // before allocating: the bytes must be there
  std::vector<double> offset(state_size), scale(state_size);
  for (double& v : offset) v = r.f64();
  for (double& v : scale) v = r.f64();
  if (!r.ok()) return false;
  LearnerParameters q = p;
  q.scaling.state_offset = std::move(offset);
  q.scaling.state_scale = std::move(scale);
  if (!q.validate().empty()) return false;
  p = std::move(q);
  return true;
}

std::uint32_t parameter_digest(const LearnerParameters& p) {
  std::vector<std::uint8_t> block;
  block.reserve(parameter_record_size());
  ByteWriter w(block);
  write_parameter_record(w, p);
  write_state_scaling(w, p);
  return crc32_of(block);
}

}  // namespace wirefit::proto
