#include "server_cli.hpp"

#include <charconv>
#include <cstdio>

#include "wirefit/key_option.hpp"

namespace wirefit::server {

void ServerCommandLine::declare(CLI::App& app) {
  app.set_config("--config", "", "read options from this file (key = value)");
  app.add_option("--listen", o.listen,
                 "where to receive experiences (loopback unless told): HOST:PORT or udp://HOST:PORT, "
                 "dds://DOMAIN/PARTITION, or several of them separated by commas; '' for none")
      ->capture_default_str();
  app.add_option("--http", o.http, "HTTP address of /metrics and /status; '' for none")->capture_default_str();
  app.add_option("--dds", o.dds,
                 "also serve Cyclone DDS DOMAIN/PARTITION (e.g. 0/lab), where clients of dds://0/lab find this "
                 "server; CYCLONEDDS_URI configures DDS");
  app.add_option("--data-dir", o.data_dir, "keep experience logs and snapshots here and restore them on start");
  app.add_option("--think-threads", o.think_threads, "think threads; 0: one less than the cores")
      ->capture_default_str();
  app.add_option("--think-batch", o.think_batch, "replays per session per turn")->capture_default_str();
  app.add_flag("--budgeted", o.budgeted, "think exactly `thinks` replays per experience (simulations)");
  app.add_option("--think-cap", o.think_cap,
                 "in real time (without --budgeted): replays per stored experience at most; thinks (the "
                 "session's thinks, the default) or none")
      ->transform(CLI::Transformer(std::map<std::string, int>{{"thinks", ThinkOptions::parameters_thinks},
                                                              {"none", ThinkOptions::unlimited}}))
      ->check(CLI::Range(-2, 1000000))
      ->default_str("thinks");
  app.add_option("--think-rate", o.think_rate,
                 "in real time: replays per second per session at most, besides the cap (0: none)")
      ->capture_default_str()->check(CLI::Range(0.0, 1e9));
  for (auto p : {ThinkPriority::normal, ThinkPriority::idle}) {
    priorities.emplace(think_priority_name(p), p);
  }
  app.add_option("--think-priority", o.think_priority,
                 "normal (a dedicated think server, lockstep simulations) or idle (think only on cycles "
                 "nothing else on the machine wants)")
      ->transform(CLI::CheckedTransformer(priorities, CLI::ignore_case).description(""))
      ->type_name("normal|idle")
      ->default_str("normal");
  app.add_option("--quality", o.quality,
                 "the quality figure reported (PROTOCOL.md §4): fresh (each experience's error scored before "
                 "training on it) or replay (the published weights' error over the newest stored experiences)")
      ->transform(CLI::CheckedTransformer(qualities, CLI::ignore_case).description(""))
      ->type_name("fresh|replay")
      ->default_str("fresh");
  app.add_option("--publish-ms", publish_ms, "snapshot interval, ms")->capture_default_str()->check(CLI::Range(1, 3600000));
  app.add_option("--persist-ms", persist_ms, "snapshot file interval, ms")->capture_default_str()->check(CLI::Range(1, 3600000));
  app.add_option("--commit-ms", commit_ms,
                 "group commit: experiences are written, fsynced and then acknowledged as durable this often, ms")
      ->capture_default_str()->check(CLI::Range(0.1, 1000.0));
  app.add_option("--client-timeout-ms", client_timeout_ms, "silence after which a client gets no snapshots, ms")
      ->capture_default_str()->check(CLI::Range(1, 86400000));
  app.add_option("--max-sessions", o.max_sessions, "sessions at most")->capture_default_str();
  app.add_option("--max-clients", o.max_clients_per_session, "clients per session at most")->capture_default_str();
  app.add_option("--max-replay", o.max_replay_capacity, "replay buffer capacity cap per session")->capture_default_str();
  app.add_option("--queue", o.queue_capacity, "experiences waiting per session (drop-oldest)")->capture_default_str();
  app.add_option("--queue-mb", queue_mb, "a session's queue in MiB at most (wide experiences get fewer places)")
      ->capture_default_str()->check(CLI::Range(0.0625, 65536.0));
  app.add_option("--session-memory-mb", session_mb,
                 "memory one session may reserve (replay buffer at capacity, queue, log buffer, network), MiB")
      ->capture_default_str()->check(CLI::Range(1.0, 1048576.0));
  app.add_option("--memory-mb", memory_mb, "memory all sessions may reserve together, MiB (0: half of the machine's or its cgroup limit, the lower)")
      ->capture_default_str()->check(CLI::Range(0.0, 1048576.0 * 64));
  app.add_option("--chunk-bytes", o.chunk_bytes, "snapshot bytes per datagram")->capture_default_str();
  app.add_option("--seed-offset", o.seed_offset,
                 "add this to every session's learner seed: servers of a population train from different seeds")
      ->capture_default_str();
  app.add_option("--pbt-peers", o.pbt_peers,
                 "population-based training (off unless given): the other servers of the population, "
                 "udp://H:P[,...] or dds://D/P; a session whose quality lags the best's by 20% takes its weights");
  app.add_option("--pbt-interval-ms", pbt_ms, "how often population-based training compares (ms)")
      ->capture_default_str();
  app.add_option("--rate-limit", o.rate_limit,
                 "datagrams a second one source address and port may send (bursts as many); 0: no limit")
      ->capture_default_str()->check(CLI::Range(0.0, 1e9));
  app.add_option("--max-datagram", o.max_datagram, "larger datagrams are refused as oversize")->capture_default_str();
  app.add_option("--snapshot-rate-mb", snapshot_rate_mb,
                 "MiB of snapshots a session may publish a second on average (0: no cap; default 4, none with "
                 "--budgeted); a large network publishes less often, so that it cannot take the receiving "
                 "thread from other sessions")
      ->check(CLI::Range(0.0, 1e6));
  app.add_option("--max-magnitude", o.max_magnitude,
                 "experiences with a state or reward component beyond +-this are refused (0: any finite value)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e300));
  auto* master = app.add_option(
      "--key", key_file,
      "the master key (wirefit-keygen --deployment): each session's key is derived from it, and each robot "
      "holds only its own (wirefit-keygen --robot; PROTOCOL.md §8)");
  app.add_option("--shared-key", shared_key_file,
                 "instead of --key: one key for every session, which every robot holds, so any robot can act as "
                 "any other (a lab whose robots trust each other; logged)")
      ->excludes(master);
  app.add_option("--session-key", session_key_files,
                 "ID:FILE, repeatable: session ID's own key; without --key only these sessions are served");
  app.add_option("--signing-key", signing_file,
                 "sign every snapshot with this Ed25519 key (wirefit-keygen --signing); robots pin FILE.pub");
  app.add_option("--http-token", http_token_file,
                 "a key file (wirefit-keygen): /status from elsewhere than loopback lists the clients heard only "
                 "with 'Authorization: Bearer <its 64 hex digits>'");
  app.add_flag("--insecure", o.insecure, "no keys: take untagged datagrams from anyone (a trusted lab network only)");
  app.add_option("--log-level", level, "trace, debug, info, warn, error, off")->capture_default_str();
}

bool ServerCommandLine::finish() {
  // PROTOCOL.md §8: secret key files, refused (exit 2) when missing, malformed or readable by others.
  const auto read_key = [](const char* option, const std::string& path, std::optional<proto::Key>& out) {
    return read_key_option("wirefit-server", option, path, out);
  };
  if (!key_file.empty() && !read_key("--key", key_file, o.key)) return false;
  if (!shared_key_file.empty()) {
    if (!read_key("--shared-key", shared_key_file, o.key)) return false;
    o.shared_key = true;
  }
  if (!signing_file.empty() && !read_key("--signing-key", signing_file, o.signing_seed)) return false;
  if (!http_token_file.empty() && !read_key("--http-token", http_token_file, o.http_token)) return false;
  for (const std::string& entry : session_key_files) {
    const auto colon = entry.find(':');
    std::uint32_t id = 0;
    const char* end = entry.data() + (colon == std::string::npos ? 0 : colon);
    if (colon == std::string::npos || std::from_chars(entry.data(), end, id).ptr != end || colon == 0 ||
        colon + 1 == entry.size()) {
      std::fprintf(stderr, "wirefit-server: --session-key '%s': expected ID:FILE\n", entry.c_str());
      return false;
    }
    std::optional<proto::Key> key;
    if (!read_key("--session-key", entry.substr(colon + 1), key)) return false;
    if (!o.session_keys.emplace(id, *key).second) {
      std::fprintf(stderr, "wirefit-server: --session-key: session %u given twice\n", id);
      return false;
    }
  }
  o.queue_bytes = static_cast<std::size_t>(queue_mb * (1 << 20));
  o.session_memory = static_cast<std::size_t>(session_mb * (1 << 20));
  o.memory = static_cast<std::size_t>(memory_mb * (1 << 20));
  o.publish_interval = std::chrono::milliseconds(publish_ms);
  if (snapshot_rate_mb >= 0) o.snapshot_rate = snapshot_rate_mb * (1 << 20);
  o.persist_interval = std::chrono::milliseconds(persist_ms);
  o.commit_interval = std::chrono::microseconds(static_cast<long>(commit_ms * 1000.0));
  o.client_timeout = std::chrono::milliseconds(client_timeout_ms);
  o.pbt_interval = std::chrono::milliseconds(pbt_ms);
  return true;
}

}  // namespace wirefit::server
