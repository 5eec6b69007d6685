// wirefit-server: the think daemon of act-learn-think-C/S (§5.3).
//
//   wirefit-server [--config FILE] [--listen udp://H:P] [--data-dir DIR] [--http H:P] …
//
// Every option can also be given in the config file (INI/TOML: `key = value`,
// the option's long name as the key; see deploy/wirefit-server.conf).
// Exit status: 0 after a graceful stop (SIGINT/SIGTERM), 2 bad options,
// 1 the sockets or the data directory could not be used.
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it
#include <boost/asio.hpp>
#include <charconv>
#include <csignal>
#include <cstdio>
#include <map>
#include <vector>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "wirefit/command_line.hpp"
#include "wirefit/key_option.hpp"
#include "wirefit/server/server.hpp"

int main(int argc, char** argv) {
  wirefit::server::ServerOptions o;
  CLI::App app{"wirefit-server: the think server of the wire-fitted neural network learner"};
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
      ->transform(CLI::Transformer(std::map<std::string, int>{{"thinks", wirefit::ThinkOptions::parameters_thinks},
                                                              {"none", wirefit::ThinkOptions::unlimited}}))
      ->check(CLI::Range(-2, 1000000))
      ->default_str("thinks");
  app.add_option("--think-rate", o.think_rate,
                 "in real time: replays per second per session at most, besides the cap (0: none)")
      ->capture_default_str()->check(CLI::Range(0.0, 1e9));
  std::map<std::string, wirefit::ThinkPriority> priorities;
  for (auto p : {wirefit::ThinkPriority::normal, wirefit::ThinkPriority::idle}) {
    priorities.emplace(wirefit::think_priority_name(p), p);
  }
  app.add_option("--think-priority", o.think_priority,
                 "normal (a dedicated think server, lockstep simulations) or idle (think only on cycles "
                 "nothing else on the machine wants)")
      ->transform(CLI::CheckedTransformer(priorities, CLI::ignore_case).description(""))
      ->type_name("normal|idle")
      ->default_str("normal");
  const std::map<std::string, wirefit::server::ServerOptions::Quality> qualities{
      {"fresh", wirefit::server::ServerOptions::Quality::fresh},
      {"replay", wirefit::server::ServerOptions::Quality::replay}};
  app.add_option("--quality", o.quality,
                 "the quality figure reported (PROTOCOL.md §4): fresh (each experience's error scored before "
                 "training on it) or replay (the published weights' error over the newest stored experiences)")
      ->transform(CLI::CheckedTransformer(qualities, CLI::ignore_case).description(""))
      ->type_name("fresh|replay")
      ->default_str("fresh");
  int publish_ms = static_cast<int>(o.publish_interval.count());
  int persist_ms = static_cast<int>(o.persist_interval.count());
  int client_timeout_ms = static_cast<int>(o.client_timeout.count());
  app.add_option("--publish-ms", publish_ms, "snapshot interval, ms")->capture_default_str()->check(CLI::Range(1, 3600000));
  app.add_option("--persist-ms", persist_ms, "snapshot file interval, ms")->capture_default_str()->check(CLI::Range(1, 3600000));
  double commit_ms = std::chrono::duration<double, std::milli>(o.commit_interval).count();
  app.add_option("--commit-ms", commit_ms,
                 "group commit: experiences are written, fsynced and then acknowledged as durable this often, ms")
      ->capture_default_str()->check(CLI::Range(0.1, 1000.0));
  app.add_option("--client-timeout-ms", client_timeout_ms, "silence after which a client gets no snapshots, ms")
      ->capture_default_str()->check(CLI::Range(1, 86400000));
  app.add_option("--max-sessions", o.max_sessions, "sessions at most")->capture_default_str();
  app.add_option("--max-clients", o.max_clients_per_session, "clients per session at most")->capture_default_str();
  app.add_option("--max-replay", o.max_replay_capacity, "replay buffer capacity cap per session")->capture_default_str();
  app.add_option("--queue", o.queue_capacity, "experiences waiting per session (drop-oldest)")->capture_default_str();
  double queue_mb = static_cast<double>(o.queue_bytes) / (1 << 20);
  app.add_option("--queue-mb", queue_mb, "a session's queue in MiB at most (wide experiences get fewer places)")
      ->capture_default_str()->check(CLI::Range(0.0625, 65536.0));
  double session_mb = static_cast<double>(o.session_memory) / (1 << 20);
  app.add_option("--session-memory-mb", session_mb,
                 "memory one session may reserve (replay buffer at capacity, queue, log buffer, network), MiB")
      ->capture_default_str()->check(CLI::Range(1.0, 1048576.0));
  double memory_mb = 0;
  app.add_option("--memory-mb", memory_mb, "memory all sessions may reserve together, MiB (0: half the machine's)")
      ->capture_default_str()->check(CLI::Range(0.0, 1048576.0 * 64));
  app.add_option("--chunk-bytes", o.chunk_bytes, "snapshot bytes per datagram")->capture_default_str();
  app.add_option("--seed-offset", o.seed_offset,
                 "add this to every session's learner seed: servers of a population train from different seeds")
      ->capture_default_str();
  app.add_option("--pbt-peers", o.pbt_peers,
                 "population-based training (off unless given): the other servers of the population, "
                 "udp://H:P[,...] or dds://D/P; a session whose quality lags the best's by 20% takes its weights");
  int pbt_ms = static_cast<int>(o.pbt_interval.count());
  app.add_option("--pbt-interval-ms", pbt_ms, "how often population-based training compares (ms)")
      ->capture_default_str();
  app.add_option("--rate-limit", o.rate_limit,
                 "datagrams a second one source address and port may send (bursts as many); 0: no limit")
      ->capture_default_str()->check(CLI::Range(0.0, 1e9));
  app.add_option("--max-datagram", o.max_datagram, "larger datagrams are refused as oversize")->capture_default_str();
  std::string key_file;
  std::vector<std::string> session_key_files;
  app.add_option("--key", key_file, "the pre-shared key of every session (PROTOCOL.md §8; wirefit-keygen makes one)");
  app.add_option("--session-key", session_key_files,
                 "ID:FILE, repeatable: session ID's own key; without --key only these sessions are served");
  std::string signing_file;
  app.add_option("--signing-key", signing_file,
                 "sign every snapshot with this Ed25519 key (wirefit-keygen --signing); robots pin FILE.pub");
  app.add_flag("--insecure", o.insecure, "no keys: take untagged datagrams from anyone (a trusted lab network only)");
  std::string level = "info";
  app.add_option("--log-level", level, "trace, debug, info, warn, error, off")->capture_default_str();
  if (const auto status = wirefit::parse_command_line(app, argc, argv, 2)) return *status;
  // PROTOCOL.md §8: secret key files, refused (exit 2) when missing, malformed or readable by others.
  const auto read_key = [](const char* option, const std::string& path, std::optional<wirefit::proto::Key>& out) {
    return wirefit::read_key_option("wirefit-server", option, path, out);
  };
  if (!key_file.empty() && !read_key("--key", key_file, o.key)) return 2;
  if (!signing_file.empty() && !read_key("--signing-key", signing_file, o.signing_seed)) return 2;
  for (const std::string& entry : session_key_files) {
    const auto colon = entry.find(':');
    std::uint32_t id = 0;
    const char* end = entry.data() + (colon == std::string::npos ? 0 : colon);
    if (colon == std::string::npos || std::from_chars(entry.data(), end, id).ptr != end || colon == 0 ||
        colon + 1 == entry.size()) {
      std::fprintf(stderr, "wirefit-server: --session-key '%s': expected ID:FILE\n", entry.c_str());
      return 2;
    }
    std::optional<wirefit::proto::Key> key;
    if (!read_key("--session-key", entry.substr(colon + 1), key)) return 2;
    if (!o.session_keys.emplace(id, *key).second) {
      std::fprintf(stderr, "wirefit-server: --session-key: session %u given twice\n", id);
      return 2;
    }
  }
  o.queue_bytes = static_cast<std::size_t>(queue_mb * (1 << 20));
  o.session_memory = static_cast<std::size_t>(session_mb * (1 << 20));
  o.memory = static_cast<std::size_t>(memory_mb * (1 << 20));
  o.publish_interval = std::chrono::milliseconds(publish_ms);
  o.persist_interval = std::chrono::milliseconds(persist_ms);
  o.commit_interval = std::chrono::microseconds(static_cast<long>(commit_ms * 1000.0));
  o.client_timeout = std::chrono::milliseconds(client_timeout_ms);
  o.pbt_interval = std::chrono::milliseconds(pbt_ms);
  // Logs go to stderr (journald under systemd); stdout carries only the ports line.
  spdlog::set_default_logger(spdlog::stderr_color_mt("wirefit-server"));
  spdlog::set_level(spdlog::level::from_str(level));
  if (const std::string problem = o.validate(); !problem.empty()) {
    std::fprintf(stderr, "wirefit-server: %s\n", problem.c_str());
    return 2;
  }
  // A file-size limit (RLIMIT_FSIZE) makes writes fail with EFBIG, which persistence reports and
  // retries, instead of killing the process.
  std::signal(SIGXFSZ, SIG_IGN);
  // Block the signals in every thread; this one waits for them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  if (o.insecure) {
    spdlog::warn("INSECURE: no keys; anyone who can reach {} can train these sessions and send weights "
                 "to their robots (a trusted lab network only)", o.listen.empty() ? o.dds : o.listen);
  }
  try {
    wirefit::server::Server server(o);
    server.start();
    // The ports, for scripts that asked for port 0.
    std::printf("listening udp %u http %u\n", server.udp_port(), server.http_port());
    std::fflush(stdout);
    int signal = 0;
    sigwait(&signals, &signal);
    spdlog::info("signal {}: stopping", signal);
    server.stop();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
