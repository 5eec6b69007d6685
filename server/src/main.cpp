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
#include <csignal>
#include <cstdio>
#include <vector>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "wirefit/command_line.hpp"
#include "server_cli.hpp"
#include "wirefit/server/server.hpp"

int main(int argc, char** argv) {
  wirefit::server::ServerCommandLine command_line;
  wirefit::server::ServerOptions& o = command_line.o;
  CLI::App app{"wirefit-server: the think server of the wire-fitted neural network learner"};
  command_line.declare(app);
  if (const auto status = wirefit::parse_command_line(app, argc, argv, 2)) return *status;
  if (!command_line.finish()) return 2;
  // Logs go to stderr (journald under systemd); stdout carries only the ports line.
  spdlog::set_default_logger(spdlog::stderr_color_mt("wirefit-server"));
  spdlog::set_level(spdlog::level::from_str(command_line.level));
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
  sigaddset(&signals, SIGUSR1);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  if (o.insecure) {
    spdlog::warn("INSECURE: no keys; anyone who can reach {} can train these sessions and send weights "
                 "to their robots (a trusted lab network only)", o.listen.empty() ? o.dds : o.listen);
  } else if (!o.signing_seed) {
    spdlog::warn("UNSIGNED: no --signing-key; robots cannot pin this server, and any holder of a session's key "
                 "can pose as it to that session's robots (wirefit-keygen --deployment makes one)");
  }
  if (o.shared_key) {
    spdlog::warn("SHARED KEY: --shared-key is every session's key; every robot that holds it can act as "
                 "any other robot (give --key a master key and each robot its own, wirefit-keygen --robot)");
  }
  try {
    wirefit::server::Server server(o);
    server.start();
    // The ports, for scripts that asked for port 0.
    std::printf("listening udp %u http %u\n", server.udp_port(), server.http_port());
    std::fflush(stdout);
    // SIGUSR1 publishes every session now (Server::publish_now); SIGINT and SIGTERM stop.
    int signal = 0;
    while (sigwait(&signals, &signal) == 0 && signal == SIGUSR1) server.publish_now();
    spdlog::info("signal {}: stopping", signal);
    server.stop();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
