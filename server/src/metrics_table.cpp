// One table of the think server's session counters, behind /metrics
// (Prometheus) and /status (JSON): every row names its /status key, its
// Prometheus family and how to read it from a session, so that a counter
// added to one is in both.
#include "metrics_table.hpp"

#include <string>
#include <variant>
#include <vector>

#include "prometheus.hpp"
#include "session.hpp"
#include "session_registry.hpp"

namespace wirefit::server {

namespace {

// A counter or gauge of one session: a count, or a real (NaN: not known yet; null in /status).
using Value = std::variant<std::uint64_t, double>;

struct Row {
  const char* key;     // in /status
  const char* metric;  // in /metrics
  const char* type;    // "counter" or "gauge"
  const char* help;
  Value (*read)(const Session&);
};

bool can_persist(const Session& s) { return !(s.log && s.log->failing()) && !s.snapshot_failing.load(); }

template <std::uint64_t (ExperienceLog::*get)() const noexcept>
Value log_count(const Session& s) {
  return s.log ? ((*s.log).*get)() : std::uint64_t{0};
}

// clang-format off
const Row rows[] = {
    {"experiences", "wirefit_session_experiences_total", "counter", "experiences accepted",
     [](const Session& s) -> Value { return s.accepted.load(); }},
    {"snapshot_id", "wirefit_session_snapshot_id", "gauge", "the id of the snapshot last published",
     [](const Session& s) -> Value { return s.snapshot_id.load(); }},
    {"snapshots", "wirefit_session_snapshots_total", "counter", "snapshots published",
     [](const Session& s) -> Value { return s.published.load(); }},
    {"snapshots_deferred", "wirefit_session_snapshots_deferred_total", "counter",
     "publishes put off to a later interval by --snapshot-rate-mb (the session's snapshot bandwidth)",
     [](const Session& s) -> Value { return s.snapshots_deferred.load(); }},
    {"quality", "wirefit_session_quality", "gauge",
     "the quality figure of the weights last published (--quality; lower is better)",
     [](const Session& s) -> Value { return s.quality.load(); }},
    {"pbt_adopted", "wirefit_session_pbt_adopted_total", "counter",
     "weights taken from a better server by population-based training",
     [](const Session& s) -> Value { return s.adopted.load(); }},
    {"alpha", "wirefit_session_alpha", "gauge", "the learning rate (the HELLO's until population-based training changes it)",
     [](const Session& s) -> Value {
       const double a = s.alpha.load();
       return std::isnan(a) ? s.hello.parameters.alpha : a;
     }},
    {"memory_reserved_bytes", "wirefit_session_memory_reserved_bytes", "gauge",
     "memory held against the budget for the session",
     [](const Session& s) -> Value { return std::uint64_t{s.reserved}; }},
    {"replay_bytes", "wirefit_session_replay_bytes", "gauge", "memory the replay buffer holds",
     [](const Session& s) -> Value { return s.engine.counters().replay_bytes; }},
    {"recent_reward", "wirefit_session_recent_reward", "gauge",
     "the reward clients report, averaged over about the last 1,000 experiences",
     [](const Session& s) -> Value { return s.recent_reward.load(std::memory_order_relaxed); }},
    {"persisted", "wirefit_session_persisted_experiences", "gauge", "experiences on disk (fsynced)",
     [](const Session& s) -> Value { return s.persisted.load(); }},
    {"restored_experiences", "wirefit_session_restored_experiences", "gauge",
     "experiences restored from the log at start",
     [](const Session& s) -> Value { return s.restored.load(); }},
    {"restored_snapshot_id", "wirefit_session_restored_snapshot_id", "gauge",
     "the id of the snapshot restored at start (0: none)",
     [](const Session& s) -> Value { return s.restored_snapshot.load(); }},
    {"persisted_snapshot_id", "wirefit_session_persisted_snapshot_id", "gauge",
     "the id of the snapshot last written to disk",
     [](const Session& s) -> Value { return s.persisted_snapshot.load(); }},
    {"torn_bytes", "wirefit_session_torn_bytes", "gauge",
     "bytes of a torn or damaged last record cut off the experience log at start",
     [](const Session& s) -> Value { return s.torn_bytes.load(); }},
    {"duplicates", "wirefit_session_duplicates_total", "counter", "resent experiences the session had already",
     [](const Session& s) -> Value { return s.duplicates.load(); }},
    {"missing", "wirefit_session_missing_total", "counter",
     "experiences a client numbered that never arrived and it can no longer send",
     [](const Session& s) -> Value { return s.missing.load(); }},
    {"forgotten", "wirefit_session_forgotten_total", "counter",
     "experiences received ahead of too many gaps whose receipt was forgotten (a resend stores them again)",
     [](const Session& s) -> Value { return s.forgotten.load(); }},
    {"damaged_records", "wirefit_session_damaged_records_total", "counter",
     "damaged experience-log records skipped on restore",
     [](const Session& s) -> Value { return s.damaged_records.load(); }},
    {"snapshot_errors", "wirefit_session_snapshot_errors_total", "counter", "snapshot files that could not be written",
     [](const Session& s) -> Value { return s.snapshot_errors.load(); }},
    {"log_errors", "wirefit_session_log_errors_total", "counter",
     "experience-log writes, fsyncs or renames that failed", &log_count<&ExperienceLog::errors>},
    {"log_refused", "wirefit_session_log_refused_total", "counter",
     "experiences not logged: the write buffer was full on a failing disk", &log_count<&ExperienceLog::refused>},
    {"can_persist", "wirefit_session_can_persist", "gauge", "1 while the session's log and snapshot are written",
     [](const Session& s) -> Value { return std::uint64_t{can_persist(s)}; }},
};
// clang-format on

nlohmann::json to_json(const Value& v) {
  if (const auto* n = std::get_if<std::uint64_t>(&v)) return *n;
  const double d = std::get<double>(v);
  return std::isnan(d) ? nlohmann::json(nullptr) : nlohmann::json(d);
}

// A session's learner counters (for_each_learner_counter), in the list's order.
std::vector<Value> learner_values(const ThinkCounters& c) {
  std::vector<Value> values;
  for_each_learner_counter([&](const CounterInfo&, const auto& value) { values.emplace_back(value); }, c);
  return values;
}

}  // namespace

void MetricsTable::write_metrics(std::ostream& m) const {
  const std::size_t n = registry_.count();
  prometheus::family(m, "wirefit_sessions", "gauge", "sessions");
  m << "wirefit_sessions " << n << '\n';
  prometheus::family(m, "wirefit_memory_budget_bytes", "gauge", "memory all sessions may reserve");
  m << "wirefit_memory_budget_bytes " << registry_.memory_budget() << '\n';
  prometheus::family(m, "wirefit_memory_reserved_bytes", "gauge", "memory the sessions reserve");
  m << "wirefit_memory_reserved_bytes " << registry_.memory_reserved() << '\n';
  prometheus::family(m, "wirefit_sessions_refused_memory_total", "counter",
                     "HELLOs that would have created a session over the memory budget");
  m << "wirefit_sessions_refused_memory_total " << registry_.refused_for_memory() << '\n';
  for (const Row& r : rows) {
    prometheus::family(m, r.metric, r.type, r.help);
    for (std::size_t i = 0; i < n; ++i) {
      const Session& s = registry_.at(i);
      std::visit([&](auto value) { prometheus::session_sample(m, r.metric, s.id, value); }, r.read(s));
    }
  }
  // One family per learner counter, named after it, its samples together as Prometheus wants.
  std::vector<std::vector<Value>> learner(n);
  for (std::size_t i = 0; i < n; ++i) learner[i] = learner_values(registry_.at(i).engine.counters());
  std::size_t column = 0;
  const ThinkCounters names;
  for_each_learner_counter(
      [&](const CounterInfo& info, const auto&) {
        const std::string metric = std::string("wirefit_session_") + info.name + (info.gauge ? "" : "_total");
        prometheus::family(m, metric.c_str(), info.gauge ? "gauge" : "counter", info.help);
        for (std::size_t i = 0; i < n; ++i) {
          std::visit([&](auto value) { prometheus::session_sample(m, metric.c_str(), registry_.at(i).id, value); },
                     learner[i][column]);
        }
        ++column;
      },
      names);
  prometheus::family(m, "wirefit_session_experiences_rejected_total", "counter", "experiences refused, by reason");
  for (std::size_t i = 0; i < n; ++i) {
    const Session& s = registry_.at(i);
    for (int r = 1; r < status_count; ++r) {
      if (const auto v = s.refused(static_cast<std::size_t>(r))) {
        m << "wirefit_session_experiences_rejected_total{session=\"" << s.id << "\",reason=\""
          << to_string(static_cast<Status>(r)) << "\"} " << v << '\n';
      }
    }
  }
}

nlohmann::json MetricsTable::status() const {
  nlohmann::json sessions = nlohmann::json::array();
  const std::size_t n = registry_.count();
  for (std::size_t i = 0; i < n; ++i) {
    const Session& s = registry_.at(i);
    // What the session is: its shape and parameters, as the server answers its HELLO.
    nlohmann::json o = {{"session", s.id},
                        {"state_size", s.state_size},
                        {"action_size", s.action_size},
                        {"hidden", s.hello.parameters.hidden},
                        {"wires", s.hello.parameters.wires},
                        {"parameter_digest", s.hello.parameter_digest},
                        {"parameters", parameter_record_json(s.hello.parameters)}};
    for (const Row& r : rows) o[r.key] = to_json(r.read(s));
    const ThinkCounters learner = s.engine.counters();
    for_each_learner_counter([&](const CounterInfo& info, const auto& value) { o[info.name] = to_json(value); },
                             learner);
    nlohmann::json rejected = nlohmann::json::object();
    for (int r = 1; r < status_count; ++r) {
      if (const auto v = s.refused(static_cast<std::size_t>(r))) {
        rejected[std::string(to_string(static_cast<Status>(r)))] = v;
      }
    }
    o["rejected"] = rejected;
    // What a restore found, and why the session cannot persist, if it cannot.
    o["restored_snapshot_file"] = s.restored_from;
    o["set_aside"] = s.set_aside;
    o["health"] = can_persist(s) ? std::string("ok")
                                 : std::string("cannot persist") +
                                       (s.log && s.log->failing() ? std::string(": ") + std::strerror(s.log->last_errno())
                                                                  : std::string());
    sessions.push_back(std::move(o));
  }
  return sessions;
}

}  // namespace wirefit::server
