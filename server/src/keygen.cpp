// wirefit-keygen: makes a pre-shared session key for wirefit-server --key
// and the robots' clients (PROTOCOL.md §8).
//
//   wirefit-keygen FILE             a session key
//   wirefit-keygen --signing FILE   a server's Ed25519 signing key, and FILE.pub
//
// Writes 32 random bytes as 64 hexadecimal digits to FILE, created with mode
// 0600 (readable by its owner only); an existing FILE is never overwritten.
// With --signing the bytes are an Ed25519 seed (wirefit-server
// --signing-key FILE) and FILE.pub (mode 0644) holds its public key, which
// robots pin (ClientOptions::server_public_key, wirefit-sim --server-key).
// Exit status: 0 written, 2 bad usage, 1 the file could not be written.
#include <unistd.h>

#include <cstdio>
#include <string>

#include "wirefit/command_line.hpp"
#include "wirefit/proto/auth.hpp"

int main(int argc, char** argv) {
  CLI::App app{"wirefit-keygen: make a pre-shared session key (64 hexadecimal digits, mode 0600)"};
  std::string path;
  bool signing = false;
  app.add_option("file", path, "the key file to create (never overwritten)")->required();
  app.add_flag("--signing", signing, "a server's Ed25519 signing key in FILE and its public key in FILE.pub");
  if (const auto status = wirefit::parse_command_line(app, argc, argv, 2)) return *status;
  const wirefit::proto::Key key = wirefit::proto::random_key();
  if (signing) {
    const std::string pub = path + ".pub";
    if (::access(pub.c_str(), F_OK) == 0) {
      std::fprintf(stderr, "wirefit-keygen: %s: File exists\n", pub.c_str());
      return 1;
    }
  }
  if (const std::string problem = wirefit::proto::write_key_file(path, key); !problem.empty()) {
    std::fprintf(stderr, "wirefit-keygen: %s\n", problem.c_str());
    return 1;
  }
  if (signing) {
    const wirefit::proto::SigningKey pair = wirefit::proto::signing_key_from_seed(key);
    if (const std::string problem = wirefit::proto::write_public_key_file(path + ".pub", pair.public_key);
        !problem.empty()) {
      std::fprintf(stderr, "wirefit-keygen: %s\n", problem.c_str());
      return 1;
    }
  }
  return 0;
}
