// wirefit-keygen: makes a pre-shared session key for wirefit-server --key
// and the robots' clients (PROTOCOL.md §8).
//
//   wirefit-keygen FILE
//
// Writes 32 random bytes as 64 hexadecimal digits to FILE, created with mode
// 0600 (readable by its owner only); an existing FILE is never overwritten.
// Exit status: 0 written, 2 bad usage, 1 the file could not be written.
#include <cstdio>
#include <string>

#include "wirefit/command_line.hpp"
#include "wirefit/proto/auth.hpp"

int main(int argc, char** argv) {
  CLI::App app{"wirefit-keygen: make a pre-shared session key (64 hexadecimal digits, mode 0600)"};
  std::string path;
  app.add_option("file", path, "the key file to create (never overwritten)")->required();
  if (const auto status = wirefit::parse_command_line(app, argc, argv, 2)) return *status;
  if (const std::string problem = wirefit::proto::write_key_file(path, wirefit::proto::random_key());
      !problem.empty()) {
    std::fprintf(stderr, "wirefit-keygen: %s\n", problem.c_str());
    return 1;
  }
  return 0;
}
