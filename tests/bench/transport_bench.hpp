#pragma once
// Transport figures of act-learn-think-C/S (wirefit-bench --transport).
#include <nlohmann/json.hpp>

namespace wirefit {

struct TransportBenchOptions {
  int runs = 3;                  ///< ingest runs (the median is reported)
  double ingest_rate = 600000;   ///< experiences per second offered
  double ingest_seconds = 2.0;
  int propagation_samples = 500;
  int acts = 200000;             ///< acts timed with and without snapshots arriving
  double loop_seconds = 0;       ///< 15 Hz loop against a busy server; 0 skips it
};

nlohmann::json transport_figures(const TransportBenchOptions& options);
/// UDP beside Cyclone DDS and ddsperf (wirefit-bench --carriers).
nlohmann::json carrier_figures(const TransportBenchOptions& options);

}  // namespace wirefit
