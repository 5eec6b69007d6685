// wirefit-keygen: makes the keys of a deployment (PROTOCOL.md §8).
//
//   wirefit-keygen FILE               a session key
//   wirefit-keygen --signing FILE     a server's Ed25519 signing key, and FILE.pub
//   wirefit-keygen --deployment DIR   all a deployment needs: DIR/session.key,
//                                     DIR/signing.key and DIR/signing.key.pub
//
// A secret key is 32 random bytes written as 64 hexadecimal digits to a file
// created with mode 0600 (readable by its owner only); an existing file is
// never overwritten. With --signing the bytes are an Ed25519 seed
// (wirefit-server --signing-key FILE) and FILE.pub (mode 0644) holds its
// public key, which robots pin (ClientOptions::server_public_key,
// wirefit-sim --server-key). Exit status: 0 written, 2 bad usage, 1 a file
// could not be written (or exists).
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

#include "wirefit/command_line.hpp"
#include "wirefit/proto/auth.hpp"

namespace {

namespace proto = wirefit::proto;

bool fail(const std::string& problem) {
  std::fprintf(stderr, "wirefit-keygen: %s\n", problem.c_str());
  return false;
}

bool absent(const std::string& path) { return ::access(path.c_str(), F_OK) != 0 || fail(path + ": File exists"); }

// A secret key in `path`; with `signing`, an Ed25519 seed and its public key in `path`.pub.
bool make(const std::string& path, bool signing) {
  if (signing && !absent(path + ".pub")) return false;
  const proto::Key key = proto::random_key();
  if (const std::string problem = proto::write_key_file(path, key); !problem.empty()) return fail(problem);
  if (!signing) return true;
  const proto::SigningKey pair = proto::signing_key_from_seed(key);
  const std::string problem = proto::write_public_key_file(path + ".pub", pair.public_key);
  return problem.empty() || fail(problem);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wirefit-keygen: make a deployment's keys (64 hexadecimal digits, mode 0600; public keys 0644)"};
  std::string path;
  bool signing = false, deployment = false;
  app.add_option("file", path, "the key file (--deployment: the directory) to create; nothing is overwritten")
      ->required();
  auto* signing_flag =
      app.add_flag("--signing", signing, "a server's Ed25519 signing key in FILE and its public key in FILE.pub");
  app.add_flag("--deployment", deployment,
               "in directory FILE: session.key (the server and every robot), signing.key (the server only) and "
               "signing.key.pub (every robot pins it)")
      ->excludes(signing_flag);
  if (const auto status = wirefit::parse_command_line(app, argc, argv, 2)) return *status;
  if (!deployment) return make(path, signing) ? 0 : 1;
  const std::string session = path + "/session.key", signing_key = path + "/signing.key";
  if (::mkdir(path.c_str(), 0700) != 0 && errno != EEXIST) {
    fail(path + ": " + std::strerror(errno));
    return 1;
  }
  if (!absent(session) || !absent(signing_key) || !absent(signing_key + ".pub")) return 1;
  if (!make(session, false) || !make(signing_key, true)) return 1;
  std::printf("%s  the session key: the server (--key) and every robot of its sessions (--key)\n"
              "%s  the server's signing key (--signing-key): the server only\n"
              "%s.pub  its public key: every robot pins it (--server-key, ClientOptions::server_public_key)\n",
              session.c_str(), signing_key.c_str(), signing_key.c_str());
  return 0;
}
