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
/// `secret`: a secret key, which must be readable by its owner only.
inline bool read_key_option(const char* program, const char* option, const std::string& path,
                            std::optional<proto::Key>& out, bool secret = true) {
  proto::Key key{};
  if (const std::string problem = proto::read_key_file(path, key, secret); !problem.empty()) {
    std::fprintf(stderr, "%s: %s %s\n", program, option, problem.c_str());
    return false;
  }
  out = key;
  return true;
}

}  // namespace wirefit
