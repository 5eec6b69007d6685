#pragma once
/// @file
/// The file operations a think server's persistence makes, behind one seam,
/// so that tests can fail a write, an fsync or a rename on demand (fault
/// injection) and every disk fault is a deterministic test. The process uses
/// the POSIX implementation unless a test installs another (`set_disk`).
///
/// Every call returns what its POSIX namesake returns and sets errno.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <sys/types.h>
#include <vector>

namespace wirefit::server {

class Disk {
 public:
  virtual ~Disk() = default;
  virtual int open(const char* path, int flags, int mode);
  virtual ssize_t write(int fd, const void* data, std::size_t size);
  virtual int fsync(int fd);
  virtual int ftruncate(int fd, off_t size);
  virtual int close(int fd);
  virtual int rename(const char* from, const char* to);
  virtual int unlink(const char* path);
};

/// The disk in use (POSIX unless a test set another).
Disk& disk() noexcept;
/// Install `d` (it must outlive its use); nullptr restores POSIX.
void set_disk(Disk* d) noexcept;

/// Write all of `bytes` to `fd`; false with errno set on the first failure.
/// `written` counts what reached the file, a failure included.
bool write_all(int fd, std::span<const std::uint8_t> bytes, std::size_t& written);
/// fsync a directory, so that a rename or a new file in it survives a crash.
bool sync_directory(const std::string& directory);
/// Replace `path` by `bytes` so that a crash at any moment leaves either the
/// old or the new content: write `path.tmp`, fsync, (keep the old file as
/// `path.1` when `keep_previous`), rename, fsync the directory. False with
/// errno set when any step failed (the old file is then untouched).
bool replace_file(const std::string& path, std::span<const std::uint8_t> bytes, bool keep_previous);
/// Whether something exists at `path`.
bool file_exists(const std::string& path) noexcept;
/// Rename `path` to `path.WHY-N` (the first N not taken), keeping a file that cannot be used for
/// inspection instead of deleting it. Returns the new name, or "" with errno set.
std::string move_aside(const std::string& path, const char* why);
/// Read a whole file; false with errno set when it cannot be opened or read.
bool read_file(const std::string& path, std::vector<std::uint8_t>& out);

}  // namespace wirefit::server
