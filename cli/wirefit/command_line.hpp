#pragma once
/// @file
/// Command-line parsing shared by wirefit-sim, wirefit-server and
/// wirefit-inspect: `--help` exits 0, and every parse or validation error
/// (unknown option, bad value, value out of range) prints CLI11's message
/// and exits with the program's own usage-error status.

#include <CLI/CLI.hpp>
#include <optional>

namespace wirefit {

/// Empty when the command line parsed; otherwise the status to exit with.
inline std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv, int usage_error) {
  try {
    app.parse(argc, argv);
    return std::nullopt;
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : usage_error;
  }
}

}  // namespace wirefit
