#include "wirefit/server/experience_log.hpp"

#include <filesystem>
#include <stdexcept>

#include "wirefit/common/byte_io.hpp"
#include "wirefit/proto/datagram.hpp"

namespace wirefit::server {
namespace {

constexpr std::uint32_t kLogMagic = 0x4c585746;  // "WFXL"
constexpr std::uint16_t kLogVersion = 1;

}  // namespace

std::size_t ExperienceLog::record_size(int state_size, int action_size) noexcept {
  return 8 + proto::experience_record_size(static_cast<std::size_t>(state_size),
                                           static_cast<std::size_t>(action_size)) + 4;
}

ExperienceLog::ExperienceLog(const std::string& directory, int state_size, int action_size,
                             std::uint64_t rotate_after, LogRestore& restore, const Visitor& visit)
    : directory_(directory),
      path_(directory + "/experiences.log"),
      state_size_(state_size),
      action_size_(action_size),
      rotate_after_(std::max<std::uint64_t>(1, rotate_after)) {
  const std::string older = path_ + ".1";
  if (std::filesystem::exists(older)) read_file(older, false, restore, visit);
  const bool exists = std::filesystem::exists(path_);
  if (exists) read_file(path_, true, restore, visit);
  open_current(!exists);
}

ExperienceLog::~ExperienceLog() {
  if (file_ != nullptr) {
    flush();
    std::fclose(file_);
  }
}

void ExperienceLog::read_file(const std::string& path, bool current, LogRestore& restore,
                              const Visitor& visit) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw std::runtime_error("cannot read " + path);
  std::vector<std::uint8_t> bytes;
  std::uint8_t chunk[1 << 16];
  for (std::size_t n; (n = std::fread(chunk, 1, sizeof chunk, f)) > 0;) {
    bytes.insert(bytes.end(), chunk, chunk + n);
  }
  std::fclose(f);
  ByteReader header(bytes);
  const std::uint32_t magic = header.u32();
  const std::uint16_t version = header.u16(), s = header.u16(), a = header.u16();
  if (!header.ok() || magic != kLogMagic || version != kLogVersion ||
      s != static_cast<std::uint16_t>(state_size_) || a != static_cast<std::uint16_t>(action_size_)) {
    throw std::runtime_error(path + " is not an experience log of this session's shape");
  }
  const std::size_t size = record_size(state_size_, action_size_);
  const std::size_t body = size - 12;
  ExperienceRecord e(state_size_, action_size_);
  std::size_t good = kHeaderSize;
  std::uint64_t records = 0;
  for (std::size_t at = kHeaderSize; at + size <= bytes.size(); at += size) {
    const std::span<const std::uint8_t> record(bytes.data() + at, size);
    ByteReader crc(record.subspan(size - 4));
    if (crc.u32() != crc32_of(record.first(size - 4))) break;
    ByteReader r(record);
    const std::uint64_t index = r.u64();
    if (!proto::read_experience_record(record.subspan(8, body), e)) break;
    visit(index, e.view());
    restore.next_index = std::max(restore.next_index, index + 1);
    ++restore.records;
    ++records;
    good = at + size;
  }
  if (good < bytes.size()) {
    // A torn or damaged tail: cut it off so that appending continues cleanly.
    restore.torn = true;
    restore.torn_bytes += bytes.size() - good;
    std::filesystem::resize_file(path, good);
  }
  if (current) in_current_ = records;
}

void ExperienceLog::open_current(bool create) {
  file_ = std::fopen(path_.c_str(), create ? "wb" : "ab");
  if (file_ == nullptr) throw std::runtime_error("cannot write " + path_);
  if (create) {
    std::vector<std::uint8_t> header;
    ByteWriter w(header);
    w.u32(kLogMagic);
    w.u16(kLogVersion);
    w.u16(static_cast<std::uint16_t>(state_size_));
    w.u16(static_cast<std::uint16_t>(action_size_));
    w.u16(0);
    w.u32(0);
    if (std::fwrite(header.data(), 1, header.size(), file_) != header.size() || std::fflush(file_) != 0) {
      throw std::runtime_error("cannot write " + path_);
    }
    in_current_ = 0;
  }
}

bool ExperienceLog::append(std::uint64_t index, const ExperienceView& e) {
  if (in_current_ >= rotate_after_) {
    // Rotate: the full file becomes .1 (replacing the older one); start a new one.
    flush();
    std::fclose(file_);
    file_ = nullptr;
    std::error_code ec;
    std::filesystem::rename(path_, path_ + ".1", ec);
    if (ec) ++errors_;
    open_current(true);
  }
  buffer_.clear();
  ByteWriter w(buffer_);
  w.u64(index);
  proto::append_experience_record(buffer_, static_cast<std::size_t>(state_size_),
                                  static_cast<std::size_t>(action_size_), e);
  w.u32(crc32_of(buffer_));
  if (std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size()) {
    ++errors_;
    return false;
  }
  ++in_current_;
  ++appended_;
  ++unflushed_;
  return true;
}

bool ExperienceLog::flush() {
  if (file_ == nullptr) return false;
  if (std::fflush(file_) != 0) {
    ++errors_;
    return false;
  }
  flushed_ += unflushed_;
  unflushed_ = 0;
  return true;
}

}  // namespace wirefit::server
