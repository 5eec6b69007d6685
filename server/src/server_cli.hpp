#pragma once
// wirefit-server's command line: every option (also a config file's key, --config) and its
// conversion into ServerOptions, the keys read from their files. main.cpp parses and runs.

#include <CLI/CLI.hpp>
#include <map>
#include <string>
#include <vector>

#include "wirefit/server/options.hpp"

namespace wirefit::server {

struct ServerCommandLine {
  ServerOptions o;
  std::string level = "info";  ///< --log-level

  /// Every option on `app`, starting from ServerOptions' defaults.
  void declare(CLI::App& app);
  /// After parsing: the keys read, the units converted. False (the problem printed) on a usage error.
  bool finish();

 private:
  std::map<std::string, ThinkPriority> priorities;
  std::map<std::string, ServerOptions::Quality> qualities{
      {"fresh", ServerOptions::Quality::fresh},
      {"replay", ServerOptions::Quality::replay}};
  int publish_ms = static_cast<int>(o.publish_interval.count());
  int persist_ms = static_cast<int>(o.persist_interval.count());
  int client_timeout_ms = static_cast<int>(o.client_timeout.count());
  double commit_ms = std::chrono::duration<double, std::milli>(o.commit_interval).count();
  double queue_mb = static_cast<double>(o.queue_bytes) / (1 << 20);
  double session_mb = static_cast<double>(o.session_memory) / (1 << 20);
  double memory_mb = 0;
  double snapshot_rate_mb = -1;  // unset: ServerOptions::snapshot_rate_in_use's default
  int pbt_ms = static_cast<int>(o.pbt_interval.count());
  std::string key_file, shared_key_file;
  std::vector<std::string> session_key_files;
  std::string signing_file;
  std::string http_token_file;
};

}  // namespace wirefit::server
