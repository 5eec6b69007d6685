// libFuzzer target: opening an experience log (server/include/wirefit/server/
// experience_log.hpp) whose current file holds these bytes. Opening repairs
// rather than fails: it never throws for a file's content, and every record
// it hands out has the session's sizes.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "wirefit/server/experience_log.hpp"

namespace {
const std::filesystem::path kDir = [] {
  const std::filesystem::path base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
  return base / ("wirefit-fuzz-log-" + std::to_string(::getpid()));
}();
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::filesystem::remove_all(kDir);
  std::filesystem::create_directories(kDir);
  {
    std::ofstream out(kDir / "experiences.log", std::ios::binary);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  wirefit::server::LogRestore restore;
  std::uint64_t visited = 0;
  wirefit::server::ExperienceLog log(kDir.string(), 3, 1, 1000, restore,
                                     [&](std::uint64_t, std::uint32_t, std::uint64_t, const wirefit::ExperienceView& e) {
                                       if (e.state.size() != 3 || e.action.size() != 1) std::abort();
                                       ++visited;
                                     });
  if (visited != restore.records) std::abort();
  return 0;
}
