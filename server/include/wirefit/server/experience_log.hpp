#pragma once
/// @file
/// A session's append-only experience log in the server's data directory.
///
/// File layout (little-endian): a 16-byte header `magic u32 "WFXL", version
/// u16 = 1, state_size u16, action_size u16, reserved u16 = 0, reserved u32
/// = 0`, then records of `index u64, experience record (PROTOCOL.md §4
/// EXPERIENCE_BATCH layout), crc32 u32` where the CRC covers the index and
/// the record. When the current file holds `rotate_after` records it becomes
/// `experiences.log.1` (replacing the older one) and a new file starts, so the
/// log never holds more than twice that many.
///
/// Opening reads `.1` and then the current file. A record that is short or
/// fails its CRC ends the good part of its file: the rest is cut off,
/// counted and reported (a torn last record after a crash), and appending
/// continues after the last good record.

#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "wirefit/common/experience.hpp"

namespace wirefit::server {

/// What opening a log found.
struct LogRestore {
  std::uint64_t records = 0;      ///< good records read
  std::uint64_t next_index = 0;   ///< one past the highest index read
  std::uint64_t torn_bytes = 0;   ///< bytes cut off after the last good record
  bool torn = false;
};

class ExperienceLog {
 public:
  using Visitor = std::function<void(std::uint64_t index, const ExperienceView& experience)>;

  /// Open or create the log in `directory` (which must exist). Calls `visit`
  /// for every good record, oldest first. Throws std::runtime_error when a
  /// file cannot be read or written or belongs to another shape.
  ExperienceLog(const std::string& directory, int state_size, int action_size,
                std::uint64_t rotate_after, LogRestore& restore, const Visitor& visit);
  ~ExperienceLog();
  ExperienceLog(const ExperienceLog&) = delete;
  ExperienceLog& operator=(const ExperienceLog&) = delete;

  /// Buffer one record (written by the next flush or when the buffer fills).
  /// Returns false on an I/O error (counted in errors()).
  bool append(std::uint64_t index, const ExperienceView& experience);
  /// Hand buffered records to the kernel (they survive a crash of the process).
  bool flush();

  std::uint64_t appended() const noexcept { return appended_; }
  std::uint64_t flushed() const noexcept { return flushed_; }
  std::uint64_t errors() const noexcept { return errors_; }
  const std::string& path() const noexcept { return path_; }

  static constexpr std::size_t kHeaderSize = 16;
  /// Bytes of one record on disk.
  static std::size_t record_size(int state_size, int action_size) noexcept;

 private:
  void open_current(bool create);
  void read_file(const std::string& path, bool current, LogRestore& restore, const Visitor& visit);

  std::string directory_, path_;
  int state_size_, action_size_;
  std::uint64_t rotate_after_;
  std::uint64_t in_current_ = 0;  // records in the current file
  std::FILE* file_ = nullptr;
  std::vector<std::uint8_t> buffer_;
  std::uint64_t appended_ = 0, flushed_ = 0, unflushed_ = 0, errors_ = 0;
};

}  // namespace wirefit::server
