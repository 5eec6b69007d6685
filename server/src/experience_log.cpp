#include "wirefit/server/experience_log.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "wirefit/proto/byte_io.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/server/disk.hpp"

namespace wirefit::server {
namespace {

constexpr std::uint32_t kLogMagic = 0x4c585746;  // "WFXL"

std::vector<std::uint8_t> header_bytes(int state_size, int action_size) {
  std::vector<std::uint8_t> header;
  ByteWriter w(header);
  w.u32(kLogMagic);
  w.u16(ExperienceLog::kVersion);
  w.u16(static_cast<std::uint16_t>(state_size));
  w.u16(static_cast<std::uint16_t>(action_size));
  w.u16(0);
  w.u32(0);
  return header;
}

}  // namespace

std::size_t ExperienceLog::record_size(int state_size, int action_size, std::uint16_t version) noexcept {
  const std::size_t client_fields = version >= 2 ? 4 + 8 : 0;
  return 8 + client_fields +
         proto::experience_record_size(static_cast<std::size_t>(state_size), static_cast<std::size_t>(action_size)) + 4;
}

ExperienceLog::ExperienceLog(const std::string& directory, int state_size, int action_size,
                             std::uint64_t rotate_after, LogRestore& restore, const Visitor& visit,
                             std::size_t max_buffer_bytes)
    : directory_(directory),
      path_(directory + "/experiences.log"),
      state_size_(state_size),
      action_size_(action_size),
      record_size_(record_size(state_size, action_size)),
      rotate_after_(std::max<std::uint64_t>(1, rotate_after)),
      max_buffer_bytes_(std::max(max_buffer_bytes, record_size_)) {
  // A crash during rotation (see the file comment) leaves `.new`: either the
  // rename into place had not happened (the current file is still there, and
  // `.new` holds only a header) or the full file had become `.1` already.
  const std::string fresh = path_ + ".new";
  if (file_exists(fresh)) {
    if (file_exists(path_)) {
      disk().unlink(fresh.c_str());
    } else if (disk().rename(fresh.c_str(), path_.c_str()) != 0) {
      throw std::runtime_error("cannot rename " + fresh + ": " + std::strerror(errno));
    }
  }
  const std::string older = path_ + ".1";
  if (file_exists(older)) read_file(older, false, restore, visit);
  if (file_exists(path_)) read_file(path_, true, restore, visit);
  // Sort and merge each client's ranges (resends and reordering interleave them in the file).
  for (auto& [client, ranges] : restore.clients) {
    std::sort(ranges.begin(), ranges.end());
    std::size_t kept = 0;
    for (const auto& r : ranges) {
      if (kept > 0 && r.first <= ranges[kept - 1].second) {
        ranges[kept - 1].second = std::max(ranges[kept - 1].second, r.second);
      } else {
        ranges[kept++] = r;
      }
    }
    ranges.resize(kept);
  }
  restored_ = restore.records;
  durable_.store(restore.records);
  if (!open_current()) {
    throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(last_errno_.load()));
  }
}

ExperienceLog::~ExperienceLog() {
  flush();
  if (fd_ >= 0) disk().close(fd_);
}

std::string ExperienceLog::set_aside(const std::string& path, const char* why, LogRestore& restore) {
  const std::string to = move_aside(path, why);
  if (to.empty()) throw std::runtime_error("cannot move " + path + " aside: " + std::strerror(errno));
  restore.set_aside.push_back(to);
  return to;
}

void ExperienceLog::read_file(const std::string& path, bool current, LogRestore& restore, const Visitor& visit) {
  std::vector<std::uint8_t> bytes;
  if (!server::read_file(path, bytes)) throw std::runtime_error("cannot read " + path + ": " + std::strerror(errno));
  std::uint16_t version = kVersion;
  bool repair = false;  // rewrite the file: a damaged header, or a version 1 current file
  bool damaged_header = false;
  {
    ByteReader header(bytes);
    const std::uint32_t magic = header.u32();
    const std::uint16_t v = header.u16(), s = header.u16(), a = header.u16();
    const bool whole = header.ok() && bytes.size() >= kHeaderSize;
    if (whole && magic == kLogMagic && (v == 1 || v == kVersion)) {
      if (s != static_cast<std::uint16_t>(state_size_) || a != static_cast<std::uint16_t>(action_size_)) {
        // Another session's shape: nothing of it can be used here, and nothing of it is deleted.
        set_aside(path, "unreadable", restore);
        return;
      }
      version = v;
      repair = current && v != kVersion;
    } else if (whole && magic == kLogMagic) {
      set_aside(path, "unreadable", restore);  // a version this build does not know
      return;
    } else {
      // The header is short, empty or damaged: the records after it are read with the session's shape.
      restore.header_repaired = damaged_header = true;
      repair = true;
    }
  }
  const std::size_t size = record_size(state_size_, action_size_, version);
  const std::size_t client_fields = version >= 2 ? 12 : 0;
  const std::size_t body = size - 12 - client_fields;
  ExperienceRecord e(state_size_, action_size_);
  std::size_t at = kHeaderSize;
  std::uint64_t records = 0;
  std::vector<std::uint8_t> kept = header_bytes(state_size_, action_size_);  // for a repair
  for (; at + size <= bytes.size(); at += size) {
    const std::span<const std::uint8_t> record(bytes.data() + at, size);
    ByteReader crc(record.subspan(size - 4));
    ByteReader r(record);
    const std::uint64_t index = r.u64();
    std::uint32_t client = 0;
    std::uint64_t client_index = 0;
    if (version >= 2) {
      client = r.u32();
      client_index = r.u64();
    }
    if (crc.u32() != crc32_of(record.first(size - 4)) ||
        !proto::read_experience_record(record.subspan(8 + client_fields, body), e)) {
      ++restore.damaged_records;  // skipped; the records after it are still whole
      continue;
    }
    visit(index, client, client_index, e.view());
    restore.next_index = std::max(restore.next_index, index + 1);
    if (version >= 2) {
      auto& ranges = restore.clients[client];
      if (!ranges.empty() && ranges.back().second == client_index) {
        ++ranges.back().second;  // the common case: the next number
      } else {
        ranges.emplace_back(client_index, client_index + 1);
      }
    }
    ++restore.records;
    ++records;
    if (repair) {
      // Rewritten as version 2: the client fields of a version 1 record are client 0, index 0.
      ByteWriter w(kept);
      const std::size_t start = kept.size();
      w.u64(index);
      w.u32(client);
      w.u64(client_index);
      kept.insert(kept.end(), record.begin() + static_cast<std::ptrdiff_t>(8 + client_fields),
                  record.begin() + static_cast<std::ptrdiff_t>(8 + client_fields + body));
      w.u32(crc32_of(std::span<const std::uint8_t>(kept).subspan(start)));
    }
  }
  const std::size_t good = std::min(at, std::max(bytes.size(), kHeaderSize));
  if (at < bytes.size() && bytes.size() > kHeaderSize) {
    restore.torn = true;  // a short tail: a record torn by a crash
    restore.torn_bytes += bytes.size() - at;
  }
  if (repair) {
    // Keep the original, then write the repaired file in its place (atomically).
    // (A version 1 file is converted whole and replaced; a damaged one is kept beside the repair.)
    if (damaged_header && !bytes.empty()) set_aside(path, "damaged", restore);
    if (!replace_file(path, kept, false)) {
      throw std::runtime_error("cannot rewrite " + path + ": " + std::strerror(errno));
    }
  } else if (good < bytes.size()) {
    // Cut the torn tail so that appending continues on a record boundary.
    const int fd = disk().open(path.c_str(), O_WRONLY, 0);
    if (fd < 0 || disk().ftruncate(fd, static_cast<off_t>(good)) != 0 || disk().fsync(fd) != 0) {
      const int error = errno;
      if (fd >= 0) disk().close(fd);
      throw std::runtime_error("cannot cut the torn tail of " + path + ": " + std::strerror(error));
    }
    disk().close(fd);
  }
  if (current) in_current_ = records;
}

bool ExperienceLog::write_header(int fd) {
  const std::vector<std::uint8_t> header = header_bytes(state_size_, action_size_);
  std::size_t written = 0;
  return write_all(fd, header, written) && disk().fsync(fd) == 0;
}

bool ExperienceLog::open_current() {
  const bool create = !file_exists(path_);
  if (create) {
    // Through `.new` and a rename, so that the file never exists without its header.
    const std::string fresh = path_ + ".new";
    const int fd = disk().open(fresh.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) return fail(errno), false;
    if (!write_header(fd) || disk().rename(fresh.c_str(), path_.c_str()) != 0 || !sync_directory(directory_)) {
      const int error = errno;
      disk().close(fd);
      disk().unlink(fresh.c_str());
      return fail(error), false;
    }
    fd_ = fd;
    in_current_ = 0;
    return true;
  }
  fd_ = disk().open(path_.c_str(), O_WRONLY | O_APPEND, 0);
  if (fd_ < 0) return fail(errno), false;
  return true;
}

void ExperienceLog::fail(int error) {
  errors_.fetch_add(1, std::memory_order_relaxed);
  last_errno_.store(error, std::memory_order_relaxed);
  failing_.store(true, std::memory_order_relaxed);
}

bool ExperienceLog::append(std::uint64_t index, std::uint32_t client, std::uint64_t client_index,
                           const ExperienceView& e) {
  record_.clear();
  proto::append_experience_record(record_, static_cast<std::size_t>(state_size_),
                                  static_cast<std::size_t>(action_size_), e);
  return append_record(index, client, client_index, record_);
}

bool ExperienceLog::append_record(std::uint64_t index, std::uint32_t client, std::uint64_t client_index,
                                  std::span<const std::uint8_t> record) {
  if (buffered_bytes_.load(std::memory_order_relaxed) + open_.size() + record_size_ > max_buffer_bytes_ ||
      record.size() + 24 != record_size_) {
    refused_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const std::size_t start = open_.size();
  open_.resize(start + record_size_);
  std::uint8_t* out = open_.data() + start;
  for (int b = 0; b < 8; ++b) out[b] = static_cast<std::uint8_t>(index >> (8 * b));
  for (int b = 0; b < 4; ++b) out[8 + b] = static_cast<std::uint8_t>(client >> (8 * b));
  for (int b = 0; b < 8; ++b) out[12 + b] = static_cast<std::uint8_t>(client_index >> (8 * b));
  std::copy(record.begin(), record.end(), out + 20);
  const std::uint32_t crc = crc32_of(std::span<const std::uint8_t>(out, record_size_ - 4));
  for (int b = 0; b < 4; ++b) out[record_size_ - 4 + b] = static_cast<std::uint8_t>(crc >> (8 * b));
  appended_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

void ExperienceLog::seal() {
  if (open_.empty()) return;
  std::lock_guard lock(sealed_mutex_);
  sealed_.insert(sealed_.end(), open_.begin(), open_.end());
  buffered_bytes_.fetch_add(open_.size(), std::memory_order_relaxed);
  open_.clear();
}

bool ExperienceLog::rotate() {
  // Prepare the new file (header, fsync) before the full one is renamed, so that every step leaves a
  // log that opens: see the constructor for `.new`.
  const std::string fresh = path_ + ".new", older = path_ + ".1";
  const int fd = disk().open(fresh.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND, 0644);
  if (fd < 0) return fail(errno), false;
  if (!write_header(fd) || disk().fsync(fd_) != 0 || disk().rename(path_.c_str(), older.c_str()) != 0) {
    const int error = errno;
    disk().close(fd);
    disk().unlink(fresh.c_str());
    return fail(error), false;
  }
  if (disk().rename(fresh.c_str(), path_.c_str()) != 0) {
    // The full file is `.1` and the new one still `.new`: the constructor completes this on the next
    // open; until then keep appending to the full one under its new name.
    const int error = errno;
    disk().close(fd);
    return fail(error), false;
  }
  sync_directory(directory_);
  disk().close(fd_);
  fd_ = fd;
  in_current_ = 0;
  return true;
}

bool ExperienceLog::commit() {
  {
    std::lock_guard lock(sealed_mutex_);
    if (writing_.empty()) {
      writing_.swap(sealed_);
    } else {  // a retry: what was sealed since joins it
      writing_.insert(writing_.end(), sealed_.begin(), sealed_.end());
      sealed_.clear();
    }
  }
  if (writing_.empty()) {
    failing_.store(false, std::memory_order_relaxed);
    return true;
  }
  if (fd_ < 0 && !open_current()) return false;
  while (writing_done_ < writing_.size()) {
    if (in_current_ >= rotate_after_ && writing_done_ % record_size_ == 0 && rotate()) {
      synced_done_ = writing_done_;  // rotate() fsynced the full file
    }
    // Up to the next rotation point (or everything when a rotation failed).
    const std::uint64_t room = in_current_ >= rotate_after_ ? ~0ULL : rotate_after_ - in_current_;
    const std::size_t record_start = writing_done_ - writing_done_ % record_size_;
    const std::size_t end = std::min<std::size_t>(
        writing_.size(),
        record_start + static_cast<std::size_t>(std::min<std::uint64_t>(room, writing_.size() / record_size_)) * record_size_);
    std::size_t written = 0;
    const bool ok = write_all(fd_, std::span<const std::uint8_t>(writing_).subspan(writing_done_, end - writing_done_), written);
    const std::size_t before = writing_done_ / record_size_;
    writing_done_ += written;
    in_current_ += writing_done_ / record_size_ - before;
    if (!ok) return fail(errno), false;
  }
  if (disk().fsync(fd_) != 0) {
    // After a failed fsync the kernel may have dropped the pages it could not write, and a later
    // fsync can succeed without them: cut what this group wrote since it was last known on disk and
    // write it again next time.
    const int error = errno;
    const off_t end = ::lseek(fd_, 0, SEEK_END);
    const std::size_t unsynced = writing_done_ - synced_done_;
    if (end >= 0 && disk().ftruncate(fd_, end - static_cast<off_t>(unsynced)) == 0) {
      in_current_ -= writing_done_ / record_size_ - synced_done_ / record_size_;
      writing_done_ = synced_done_;
    }
    return fail(error), false;
  }
  durable_.fetch_add(writing_.size() / record_size_, std::memory_order_relaxed);
  buffered_bytes_.fetch_sub(writing_.size(), std::memory_order_relaxed);
  writing_.clear();
  writing_done_ = synced_done_ = 0;
  failing_.store(false, std::memory_order_relaxed);
  return true;
}

bool ExperienceLog::flush() {
  seal();
  return commit();
}

}  // namespace wirefit::server
