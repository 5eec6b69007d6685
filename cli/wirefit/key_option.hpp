#pragma once
/// @file
/// A key file named on a program's command line (PROTOCOL.md §8), read with
/// proto::read_key_file: refused with the program's and the option's name
/// and the reason on stderr, so that the program exits with its usage-error
/// status.

#include <cstdio>
#include <optional>
#include <string>

#include "wirefit/proto/auth.hpp"

namespace wirefit {

/// True and `out` set when read; false (and the reason printed) otherwise.
/// `secret`: a secret key file (proto::read_key_file), else a public key file
/// (proto::read_public_key_file).
inline bool read_key_option(const char* program, const char* option, const std::string& path,
                            std::optional<proto::Key>& out, bool secret = true) {
  proto::Key key{};
  const std::string problem = secret ? proto::read_key_file(path, key) : proto::read_public_key_file(path, key);
  if (!problem.empty()) {
    std::fprintf(stderr, "%s: %s %s\n", program, option, problem.c_str());
    return false;
  }
  out = key;
  return true;
}

}  // namespace wirefit
