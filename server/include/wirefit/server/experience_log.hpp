#pragma once
/// @file
/// A session's append-only experience log in the server's data directory.
///
/// File layout (little-endian): a 16-byte header `magic u32 "WFXL", version
/// u16 = 2, state_size u16, action_size u16, reserved u16 = 0, reserved u32
/// = 0`, then fixed-size records of `index u64, client u32, client_index
/// u64, experience record (PROTOCOL.md §4 EXPERIENCE_BATCH layout), crc32
/// u32`, where the CRC covers everything before it in the record, `index` is
/// the session's numbering and (`client`, `client_index`) the sending
/// client's (PROTOCOL.md §6: what a resending client is told it need not
/// send again). Version 1 files (records without the client fields) are read
/// too; a version 1 current file is rewritten as version 2 when opened.
///
/// Durability: `append` only buffers. `seal` (called under the same lock
/// as `append`) closes a group of records, and `commit` writes the sealed
/// groups, fsyncs and reports whether they are durable: group commit. A
/// failed commit keeps its records and retries them at the next one, within
/// a bound in bytes (`max_buffer_bytes`); records beyond it are refused and
/// counted. No I/O error throws or ends the process.
///
/// When the current file holds `rotate_after` records, a new file is
/// prepared (`experiences.log.new`: header, fsync), the full one becomes
/// `experiences.log.1` (replacing the older one) and the new one takes its
/// place, then the directory is fsynced, so that a crash at any step leaves
/// a restorable log.
///
/// Opening reads `.1` and then the current file, and repairs rather than
/// deletes: a record that fails its CRC is skipped and counted (records are
/// of fixed size, so those after it are still found); a short tail (a torn
/// last record) is cut off and counted; a damaged or missing header is
/// rewritten from the session's shape, the damaged file first kept as
/// `<name>.damaged-N`; a file of another shape or version is moved aside to
/// `<name>.unreadable-N`. Nothing is ever deleted.

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "wirefit/common/experience.hpp"

namespace wirefit::server {

/// What opening a log found.
struct LogRestore {
  std::uint64_t records = 0;          ///< good records read
  std::uint64_t next_index = 0;       ///< one past the highest index read
  std::uint64_t torn_bytes = 0;       ///< bytes of a short tail cut off
  bool torn = false;
  std::uint64_t damaged_records = 0;  ///< records that failed their CRC, skipped
  bool header_repaired = false;       ///< a damaged, short or empty header was rewritten
  std::vector<std::string> set_aside; ///< files moved aside (unreadable, or kept before a repair)
  /// Per client, the ranges [first, last + 1) of its numbers that were read (version 2 records),
  /// sorted and merged: what a resending client need not send again.
  std::map<std::uint32_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> clients;
};

class ExperienceLog {
 public:
  /// The write buffer's default bound: what a failing disk may hold back.
  static constexpr std::size_t kDefaultBufferBytes = std::size_t{64} << 20;
  using Visitor = std::function<void(std::uint64_t index, std::uint32_t client, std::uint64_t client_index,
                                     const ExperienceView& experience)>;

  /// Open or create the log in `directory` (which must exist). Calls `visit`
  /// for every good record, oldest first. Throws std::runtime_error only when
  /// the directory cannot be written at all (the session cannot persist).
  ExperienceLog(const std::string& directory, int state_size, int action_size, std::uint64_t rotate_after,
                LogRestore& restore, const Visitor& visit, std::size_t max_buffer_bytes = kDefaultBufferBytes);
  ~ExperienceLog();
  ExperienceLog(const ExperienceLog&) = delete;
  ExperienceLog& operator=(const ExperienceLog&) = delete;

  /// Buffer one record. False (and counted in refused()) when the buffer is
  /// at its bound because the disk has refused writes for a while.
  bool append(std::uint64_t index, std::uint32_t client, std::uint64_t client_index, const ExperienceView& e);
  /// The same, from a record already in the EXPERIENCE_BATCH record layout (a datagram's bytes).
  bool append_record(std::uint64_t index, std::uint32_t client, std::uint64_t client_index,
                     std::span<const std::uint8_t> record);
  /// Close the group of records appended so far for the next commit. Call
  /// under the lock that serialises `append`. Cheap (no I/O).
  void seal();
  /// Write every sealed record, rotating as needed, and fsync. True when all
  /// of them are durable; false on an I/O error (they stay sealed and are
  /// retried next time). One thread at a time.
  bool commit();
  /// Hand buffered records to the kernel and fsync: seal + commit, for a
  /// caller that holds no other lock.
  bool flush();

  std::uint64_t appended() const noexcept { return appended_.load(); }
  /// Records known to be on disk (fsynced), restored ones included.
  std::uint64_t durable() const noexcept { return durable_.load(); }
  std::uint64_t refused() const noexcept { return refused_.load(); }
  /// Failed writes, fsyncs, renames and rotations, and the errno of the latest.
  std::uint64_t errors() const noexcept { return errors_.load(); }
  int last_errno() const noexcept { return last_errno_.load(); }
  /// True while the latest commit failed (the session cannot persist now).
  bool failing() const noexcept { return failing_.load(); }
  const std::string& path() const noexcept { return path_; }

  static constexpr std::size_t kHeaderSize = 16;
  static constexpr std::uint16_t kVersion = 2;
  /// Bytes of one record on disk (version 2; version 1 lacks the 12 bytes of client fields).
  static std::size_t record_size(int state_size, int action_size, std::uint16_t version = kVersion) noexcept;

 private:
  void read_file(const std::string& path, bool current, LogRestore& restore, const Visitor& visit);
  bool open_current();
  bool write_header(int fd);
  bool rotate();
  void fail(int error);
  std::string set_aside(const std::string& path, const char* why, LogRestore& restore);

  std::string directory_, path_;
  int state_size_, action_size_;
  std::size_t record_size_;
  std::uint64_t rotate_after_;
  std::size_t max_buffer_bytes_;
  int fd_ = -1;
  std::uint64_t in_current_ = 0;          // records in the current file (commit thread)
  // Appending side (the caller's lock): the open group.
  std::vector<std::uint8_t> open_, record_;
  // Sealed groups waiting for commit: handed over under `sealed_mutex_`.
  std::mutex sealed_mutex_;
  std::vector<std::uint8_t> sealed_;
  std::vector<std::uint8_t> writing_;     // commit thread: what it is writing now
  std::size_t writing_done_ = 0;          // bytes of writing_ already in the file
  std::size_t synced_done_ = 0;           // of those, bytes known to be on disk (before a rotation)
  std::atomic<std::size_t> buffered_bytes_{0};
  std::atomic<std::uint64_t> appended_{0}, durable_{0}, refused_{0}, errors_{0};
  std::uint64_t restored_ = 0;
  std::atomic<int> last_errno_{0};
  std::atomic<bool> failing_{false};
};

}  // namespace wirefit::server
