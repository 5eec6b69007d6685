#pragma once
// The pre-shared key of the tests' sessions (PROTOCOL.md §8): one random key
// per test process, and a key file holding it for the programs it starts.

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "wirefit/proto/auth.hpp"

namespace wirefit::testing {

inline const proto::Key& test_key() {
  static const proto::Key key = proto::random_key();
  return key;
}

/// A file (mode 0600) holding test_key(), removed when the process exits.
inline const std::string& test_key_file() {
  static const std::string path = [] {
    const std::string p = (std::filesystem::temp_directory_path() /
                           ("wirefit-test-" + std::to_string(::getpid()) + ".key")).string();
    std::filesystem::remove(p);
    if (const std::string problem = proto::write_key_file(p, test_key()); !problem.empty()) {
      throw std::runtime_error(problem);
    }
    std::atexit([] { std::filesystem::remove(test_key_file()); });
    return p;
  }();
  return path;
}

}  // namespace wirefit::testing
