// The transport's rows of /metrics and its fields of /status (the per-session ones are the
// client table's).

#include "listener.hpp"
#include "prometheus.hpp"

namespace wirefit::server {

void Listener::write_metrics(std::ostream& m) const {
  using prometheus::family;
  family(m, "wirefit_datagrams_received_total", "counter", "UDP datagrams received");
  m << "wirefit_datagrams_received_total " << received_.load() << '\n';
  family(m, "wirefit_datagrams_rejected_total", "counter", "datagrams dropped, by reason (PROTOCOL.md)");
  for (int i = 1; i < proto::decode_error_count; ++i) {
    m << "wirefit_datagrams_rejected_total{reason=\"" << proto::to_string(static_cast<proto::DecodeError>(i))
      << "\"} " << rejected_[static_cast<std::size_t>(i)].load() << '\n';
  }
  family(m, "wirefit_datagrams_sent_total", "counter", "datagrams sent");
  m << "wirefit_datagrams_sent_total " << sent_.load() << '\n';
  family(m, "wirefit_send_errors_total", "counter", "datagrams the socket refused");
  m << "wirefit_send_errors_total " << send_errors_.load() << '\n';
  family(m, "wirefit_datagrams_unexpected_total", "counter", "valid datagrams of a type servers do not take");
  m << "wirefit_datagrams_unexpected_total " << unexpected_.load() << '\n';
  family(m, "wirefit_sessions_refused_total", "counter", "sessions not created (limit reached or failure)");
  m << "wirefit_sessions_refused_total " << sessions_refused_.load() << '\n';
  clients_.write_metrics(m);
}

nlohmann::json Listener::status() const {
  nlohmann::json rejected = nlohmann::json::object();
  for (int i = 1; i < proto::decode_error_count; ++i) {
    rejected[std::string(proto::to_string(static_cast<proto::DecodeError>(i)))] =
        rejected_[static_cast<std::size_t>(i)].load();
  }
  std::uint64_t dropped = 0;
  for (const auto& l : carriers_) dropped += l->dropped();
  return {{"server_id", id_}, {"udp_port", port_}, {"links", links()}, {"link_dropped", dropped},
          {"authentication", options_.insecure ? "off" : "keyed"},
          {"snapshots_signed", signing_.has_value()}, {"cookies_sent", cookies_sent_.load()},
          {"datagrams_received", received_.load()},
          {"datagrams_rejected", rejected}, {"datagrams_unexpected", unexpected_.load()},
          {"experiences_received", experiences_.load()}};
}

}  // namespace wirefit::server
