#pragma once
// One table of the think server's session counters, from which both /metrics
// (Prometheus text) and /status (JSON) are written, so that the two never
// disagree about a name, a meaning or a value.

#include <nlohmann/json.hpp>
#include <ostream>

namespace wirefit::server {

class SessionRegistry;

class MetricsTable {
 public:
  explicit MetricsTable(const SessionRegistry& registry) : registry_(registry) {}
  /// The server-wide gauges and one sample per session of every row.
  void write_metrics(std::ostream& out) const;
  /// One JSON object per session: what identifies it, then every row.
  nlohmann::json status() const;

 private:
  const SessionRegistry& registry_;
};

}  // namespace wirefit::server
