// One table of the think server's session counters, behind /metrics
// (Prometheus) and /status (JSON).
#include "session.hpp"
#include "prometheus.hpp"

namespace wirefit::server {

// ---- reporting ------------------------------------------------------------------

void Core::write_metrics(std::ostream& m) const {
  const std::size_t n = session_count_.load(std::memory_order_acquire);
  prometheus::family(m, "wirefit_sessions", "gauge", "sessions");
  m << "wirefit_sessions " << n << '\n';
  prometheus::family(m, "wirefit_memory_budget_bytes", "gauge", "memory all sessions may reserve");
  m << "wirefit_memory_budget_bytes " << memory_budget_ << '\n';
  prometheus::family(m, "wirefit_memory_reserved_bytes", "gauge", "memory the sessions reserve");
  m << "wirefit_memory_reserved_bytes " << reserved_.load() << '\n';
  prometheus::family(m, "wirefit_sessions_refused_memory_total", "counter",
                     "HELLOs that would have created a session over the memory budget");
  m << "wirefit_sessions_refused_memory_total " << refused_memory_.load() << '\n';
  struct Field {
    const char* name;
    const char* type;
    const char* help;
    std::atomic<std::uint64_t> Session::*field;
  };
  static const Field fields[] = {
      {"wirefit_session_experiences_total", "counter", "experiences accepted", &Session::accepted},
      {"wirefit_session_snapshots_total", "counter", "snapshots published", &Session::published},
      {"wirefit_session_persisted_experiences", "gauge", "experiences on disk (fsynced)", &Session::persisted},
      {"wirefit_session_duplicates_total", "counter", "resent experiences the session had already",
       &Session::duplicates},
      {"wirefit_session_missing_total", "counter",
       "experiences a client numbered that never arrived and it can no longer send", &Session::missing},
      {"wirefit_session_forgotten_total", "counter",
       "experiences received ahead of too many gaps whose receipt was forgotten (a resend stores them again)",
       &Session::forgotten},
      {"wirefit_session_damaged_records_total", "counter", "damaged experience-log records skipped on restore",
       &Session::damaged_records},
      {"wirefit_session_snapshot_errors_total", "counter", "snapshot files that could not be written",
       &Session::snapshot_errors},
  };
  const auto id = [this](std::size_t i) { return slots_[i]->id; };
  for (const auto& f : fields) {
    prometheus::per_session(m, f.name, f.type, f.help, n, id,
                            [&](std::size_t i) { return ((*slots_[i]).*f.field).load(); });
  }
  struct EngineField {
    const char* name;
    const char* help;
    std::uint64_t ThinkCounters::*field;
  };
  static const EngineField engine_fields[] = {
      {"wirefit_session_stored_total", "experiences stored in the replay buffer", &ThinkCounters::stored},
      {"wirefit_session_replay_overwritten_total",
       "stored experiences overwritten, oldest first, by a full replay buffer", &ThinkCounters::replay_overwritten},
      {"wirefit_session_thinks_total", "experience replays", &ThinkCounters::replays},
      {"wirefit_session_divergence_resets_total", "weight resets after divergence",
       &ThinkCounters::divergence_resets},
      {"wirefit_session_nonfinite_restores_total",
       "training rounds that left a weight non-finite, undone (nothing non-finite is published)",
       &ThinkCounters::nonfinite_restores},
      {"wirefit_session_rewards_saturated_total",
       "stored experiences whose reward the transform (Eq 3.6) saturates, |r| > 2", &ThinkCounters::rewards_saturated},
      {"wirefit_session_queue_dropped_total", "experiences dropped from a full queue", &ThinkCounters::queue_dropped},
  };
  for (const auto& f : engine_fields) {
    prometheus::per_session(m, f.name, "counter", f.help, n, id,
                            [&](std::size_t i) { return slots_[i]->engine.counters().*f.field; });
  }
  prometheus::per_session(m, "wirefit_session_replay_bytes", "gauge", "memory the replay buffer holds", n, id,
                          [&](std::size_t i) { return slots_[i]->engine.counters().replay_bytes; });
  struct LogField {
    const char* name;
    const char* help;
    std::uint64_t (ExperienceLog::*get)() const noexcept;
  };
  static const LogField log_fields[] = {
      {"wirefit_session_log_errors_total", "experience-log writes, fsyncs or renames that failed", &ExperienceLog::errors},
      {"wirefit_session_log_refused_total", "experiences not logged: the write buffer was full on a failing disk",
       &ExperienceLog::refused},
  };
  for (const auto& f : log_fields) {
    prometheus::per_session(m, f.name, "counter", f.help, n, id, [&](std::size_t i) {
      return slots_[i]->log ? ((*slots_[i]->log).*f.get)() : std::uint64_t{0};
    });
  }
  prometheus::per_session(m, "wirefit_session_can_persist", "gauge", "1 while the session's log and snapshot are written",
                          n, id, [&](std::size_t i) {
                            const Session& s = *slots_[i];
                            return std::uint64_t{!(s.log && s.log->failing()) && !s.snapshot_failing.load()};
                          });
  prometheus::family(m, "wirefit_session_experiences_rejected_total", "counter", "experiences refused, by reason");
  for (std::size_t i = 0; i < n; ++i) {
    for (int r = 1; r < status_count; ++r) {
      if (const auto v = slots_[i]->refused(static_cast<std::size_t>(r))) {
        m << "wirefit_session_experiences_rejected_total{session=\"" << slots_[i]->id << "\",reason=\""
          << to_string(static_cast<Status>(r)) << "\"} " << v << '\n';
      }
    }
  }
}

nlohmann::json Core::status() const {
  nlohmann::json sessions = nlohmann::json::array();
  const std::size_t n = session_count_.load(std::memory_order_acquire);
  for (std::size_t i = 0; i < n; ++i) {
    const Session& s = *slots_[i];
    const ThinkCounters c = s.engine.counters();
    nlohmann::json rejected = nlohmann::json::object();
    for (int r = 1; r < status_count; ++r) {
      if (const auto v = s.refused(static_cast<std::size_t>(r))) {
        rejected[std::string(to_string(static_cast<Status>(r)))] = v;
      }
    }
    sessions.push_back({{"session", s.id}, {"state_size", s.state_size}, {"action_size", s.action_size},
                        {"hidden", s.hello.parameters.hidden}, {"wires", s.hello.parameters.wires},
                        {"parameter_digest", s.hello.parameter_digest},
                        {"experiences", s.accepted.load()}, {"stored", c.stored},
                        {"replay_overwritten", c.replay_overwritten},
                        {"thinks", c.replays}, {"snapshot_id", s.snapshot_id.load()},
                        {"snapshots", s.published.load()}, {"divergence_resets", c.divergence_resets},
                        {"quality", std::isnan(s.quality.load()) ? nlohmann::json(nullptr) : nlohmann::json(s.quality.load())},
                        {"pbt_adopted", s.adopted.load()},
                        {"alpha", std::isnan(s.alpha.load()) ? s.hello.parameters.alpha : s.alpha.load()},
                        {"nonfinite_restores", c.nonfinite_restores},
                        {"rewards_saturated", c.rewards_saturated},
                        {"memory_reserved_bytes", s.reserved}, {"replay_bytes", c.replay_bytes},
                        {"recent_reward", s.recent_reward.load(std::memory_order_relaxed)},
                        {"queue_dropped", c.queue_dropped}, {"rejected", rejected},
                        {"parameters", parameter_record_json(s.hello.parameters)},
                        {"persisted", s.persisted.load()}, {"restored_experiences", s.restored.load()},
                        {"restored_snapshot_id", s.restored_snapshot.load()},
                        {"persisted_snapshot_id", s.persisted_snapshot.load()},
                        {"torn_bytes", s.torn_bytes.load()},
                        {"duplicates", s.duplicates.load()}, {"missing", s.missing.load()},
                        {"forgotten", s.forgotten.load()},
                        {"damaged_records", s.damaged_records.load()},
                        {"restored_snapshot_file", s.restored_from}, {"set_aside", s.set_aside},
                        {"log_errors", s.log ? s.log->errors() : 0}, {"log_refused", s.log ? s.log->refused() : 0},
                        {"health", !(s.log && s.log->failing()) && !s.snapshot_failing.load()
                                       ? std::string("ok")
                                       : std::string("cannot persist") +
                                             (s.log && s.log->failing()
                                                  ? std::string(": ") + std::strerror(s.log->last_errno())
                                                  : std::string())}});
  }
  return sessions;
}

}  // namespace wirefit::server
