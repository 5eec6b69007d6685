#include "wirefit/server/disk.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <vector>

namespace wirefit::server {
namespace {

Disk& posix() noexcept {
  static Disk d;
  return d;
}
std::atomic<Disk*> current{nullptr};

std::string parent_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash == 0 ? 1 : slash);
}

}  // namespace

int Disk::open(const char* path, int flags, int mode) { return ::open(path, flags | O_CLOEXEC, mode); }
ssize_t Disk::write(int fd, const void* data, std::size_t size) { return ::write(fd, data, size); }
int Disk::fsync(int fd) { return ::fsync(fd); }
int Disk::ftruncate(int fd, off_t size) { return ::ftruncate(fd, size); }
int Disk::close(int fd) { return ::close(fd); }
int Disk::rename(const char* from, const char* to) { return ::rename(from, to); }
int Disk::unlink(const char* path) { return ::unlink(path); }

Disk& disk() noexcept {
  Disk* d = current.load(std::memory_order_acquire);
  return d != nullptr ? *d : posix();
}

void set_disk(Disk* d) noexcept { current.store(d, std::memory_order_release); }

bool write_all(int fd, std::span<const std::uint8_t> bytes, std::size_t& written) {
  written = 0;
  while (written < bytes.size()) {
    const ssize_t n = disk().write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = EIO;
      return false;
    }
    written += static_cast<std::size_t>(n);
  }
  return true;
}

bool sync_directory(const std::string& directory) {
  const int fd = disk().open(directory.c_str(), O_RDONLY | O_DIRECTORY, 0);
  if (fd < 0) return false;
  const bool ok = disk().fsync(fd) == 0;
  const int saved = errno;
  disk().close(fd);
  errno = saved;
  return ok;
}

bool file_exists(const std::string& path) noexcept { return ::access(path.c_str(), F_OK) == 0; }

bool replace_file(const std::string& path, std::span<const std::uint8_t> bytes, bool keep_previous) {
  const std::string temporary = path + ".tmp";
  const int fd = disk().open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return false;
  std::size_t written = 0;
  bool ok = write_all(fd, bytes, written) && disk().fsync(fd) == 0;
  int saved = errno;
  disk().close(fd);
  if (ok && keep_previous && file_exists(path)) {
    // The previous file stays as `.1`: a damaged new one still leaves a good one.
    ok = disk().rename(path.c_str(), (path + ".1").c_str()) == 0;
    saved = errno;
  }
  if (ok) {
    ok = disk().rename(temporary.c_str(), path.c_str()) == 0;
    saved = errno;
  }
  if (!ok) {
    disk().unlink(temporary.c_str());
    errno = saved;
    return false;
  }
  return sync_directory(parent_of(path));
}

std::string move_aside(const std::string& path, const char* why) {
  for (int n = 1;; ++n) {
    const std::string to = path + "." + why + "-" + std::to_string(n);
    if (file_exists(to)) continue;
    return disk().rename(path.c_str(), to.c_str()) == 0 ? to : std::string();
  }
}

bool read_file(const std::string& path, std::vector<std::uint8_t>& out) {
  out.clear();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  std::uint8_t chunk[1 << 16];
  while (true) {
    const ssize_t n = ::read(fd, chunk, sizeof chunk);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int saved = errno;
      ::close(fd);
      errno = saved;
      return false;
    }
    if (n == 0) break;
    out.insert(out.end(), chunk, chunk + n);
  }
  ::close(fd);
  return true;
}

}  // namespace wirefit::server
