#pragma once
// Prometheus text exposition (format 0.0.4), shared by every part of the
// server that reports metrics.

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ostream>

namespace wirefit::server::prometheus {

/// The HELP and TYPE lines that open a metric family.
inline void family(std::ostream& m, const char* name, const char* type, const char* help) {
  m << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
}

/// A real value as the text format writes it: NaN, +Inf, -Inf or the shortest exact decimal.
inline void real(std::ostream& m, double v) {
  if (std::isnan(v)) {
    m << "NaN";
  } else if (std::isinf(v)) {
    m << (v > 0 ? "+Inf" : "-Inf");
  } else {
    char text[32];
    std::snprintf(text, sizeof text, "%.17g", v);
    m << text;
  }
}

/// One sample with a session label.
inline void session_sample(std::ostream& m, const char* name, std::uint32_t session, std::uint64_t value) {
  m << name << "{session=\"" << session << "\"} " << value << '\n';
}
inline void session_sample(std::ostream& m, const char* name, std::uint32_t session, double value) {
  m << name << "{session=\"" << session << "\"} ";
  real(m, value);
  m << '\n';
}

/// A family with one sample per session: `value(i)` for session `id(i)`, i < n.
template <typename Id, typename Value>
void per_session(std::ostream& m, const char* name, const char* type, const char* help, std::size_t n, Id id,
                 Value value) {
  family(m, name, type, help);
  for (std::size_t i = 0; i < n; ++i) session_sample(m, name, id(i), value(i));
}

}  // namespace wirefit::server::prometheus
