#pragma once
// The keys of the tests' sessions (PROTOCOL.md §8): one random master key per
// test process (the servers' --key), each session's robot key derived from it
// (what wirefit-keygen --robot writes), and key files holding them for the
// programs a test starts.

#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>

#include "wirefit/proto/auth.hpp"

namespace wirefit::testing {

/// The servers' master key.
inline const proto::Key& test_key() {
  static const proto::Key key = proto::random_key();
  return key;
}

/// Session `session`'s key under test_key(): what its robots hold.
inline const proto::Key& robot_key(std::uint32_t session) {
  static std::mutex mutex;
  static std::map<std::uint32_t, proto::Key> keys;  // nodes stay put: the references stay good
  std::lock_guard lock(mutex);
  return keys.try_emplace(session, proto::session_key(test_key(), session)).first->second;
}

namespace detail {
// A file (mode 0600) named `name` in the temporary directory holding `key`, removed when the
// process exits.
inline std::string key_file(const std::string& name, const proto::Key& key) {
  static std::mutex mutex;
  static std::map<std::string, std::string> made;
  std::lock_guard lock(mutex);
  if (const auto it = made.find(name); it != made.end()) return it->second;
  const std::string p =
      (std::filesystem::temp_directory_path() / ("wirefit-test-" + std::to_string(::getpid()) + "-" + name))
          .string();
  std::filesystem::remove(p);
  if (const std::string problem = proto::write_key_file(p, key); !problem.empty()) throw std::runtime_error(problem);
  if (made.empty()) {
    std::atexit([] {
      for (const auto& [unused, path] : made) std::filesystem::remove(path);
    });
  }
  return made.emplace(name, p).first->second;
}
}  // namespace detail

/// A file holding test_key(): a server's --key.
inline std::string test_key_file() { return detail::key_file("master.key", test_key()); }
/// A file holding robot_key(session): a robot's --key.
inline std::string robot_key_file(std::uint32_t session) {
  return detail::key_file("robot-" + std::to_string(session) + ".key", robot_key(session));
}

}  // namespace wirefit::testing
