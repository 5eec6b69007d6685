// wirefit-keygen: makes the keys of a deployment (PROTOCOL.md §8).
//
//   wirefit-keygen FILE               a secret key (a master key, a session's own key, a token)
//   wirefit-keygen --signing FILE     a server's Ed25519 signing key, and FILE.pub
//   wirefit-keygen --deployment DIR   all a deployment's server needs: DIR/master.key,
//                                     DIR/signing.key and DIR/signing.key.pub
//   wirefit-keygen --robot ID --master MASTER FILE
//                                     session ID's robot key, derived from the master key
//                                     (proto::session_key): the one key its robot holds
//
// A secret key is 32 random bytes written as 64 hexadecimal digits to a file
// created with mode 0600 (readable by its owner only); an existing file is
// never overwritten. A robot key is derived, not random: the server derives
// the same from its master key, so robots can be added without restarting it.
// With --signing the bytes are an Ed25519 seed
// (wirefit-server --signing-key FILE) and FILE.pub (mode 0644) holds its
// public key, which robots pin (ClientOptions::server_public_key,
// wirefit-sim --server-key). Exit status: 0 written, 2 bad usage, 1 a file
// could not be written (or exists).
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <optional>
#include <string>

#include "wirefit/command_line.hpp"
#include "wirefit/key_option.hpp"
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
  std::string path, master_file;
  bool signing = false, deployment = false;
  std::uint32_t robot = 0;
  app.add_option("file", path, "the key file (--deployment: the directory) to create; nothing is overwritten")
      ->required();
  auto* signing_flag =
      app.add_flag("--signing", signing, "a server's Ed25519 signing key in FILE and its public key in FILE.pub");
  auto* deployment_flag =
      app.add_flag("--deployment", deployment,
                   "in directory FILE: master.key (the server's --key: each session's key is derived from it), "
                   "signing.key (the server's --signing-key) and signing.key.pub (every robot pins it)")
          ->excludes(signing_flag);
  auto* robot_option =
      app.add_option("--robot", robot,
                     "session ID's robot key in FILE, derived from --master: the robot's --key (ClientOptions::key)")
          ->check(CLI::Range(1u, 0xffffffffu))
          ->excludes(signing_flag)
          ->excludes(deployment_flag);
  app.add_option("--master", master_file, "with --robot: the deployment's master key (the server's --key)")
      ->needs(robot_option);
  robot_option->needs("--master");
  if (const auto status = wirefit::parse_command_line(app, argc, argv, 2)) return *status;
  if (robot != 0) {
    std::optional<proto::Key> master;
    if (!wirefit::read_key_option("wirefit-keygen", "--master", master_file, master)) return 2;
    const std::string problem = proto::write_key_file(path, proto::session_key(*master, robot));
    return problem.empty() || fail(problem) ? 0 : 1;
  }
  if (!deployment) return make(path, signing) ? 0 : 1;
  const std::string master = path + "/master.key", signing_key = path + "/signing.key";
  if (::mkdir(path.c_str(), 0700) != 0 && errno != EEXIST) {
    fail(path + ": " + std::strerror(errno));
    return 1;
  }
  if (!absent(master) || !absent(signing_key) || !absent(signing_key + ".pub")) return 1;
  if (!make(master, false) || !make(signing_key, true)) return 1;
  std::printf("%s  the master key: the server only (--key); each session's key is derived from it\n"
              "%s  the server's signing key (--signing-key): the server only\n"
              "%s.pub  its public key: every robot pins it (--server-key, ClientOptions::server_public_key)\n"
              "a robot of session ID: wirefit-keygen --robot ID --master %s robot-ID.key, its --key\n",
              master.c_str(), signing_key.c_str(), signing_key.c_str(), master.c_str());
  return 0;
}
