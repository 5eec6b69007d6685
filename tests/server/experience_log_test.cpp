// The server's experience log: round trip with the clients' numbering, a
// torn last record, damaged records and headers (flip, truncation at every
// header length, 0 bytes), another shape, version 1 files, rotation, and
// disk faults injected through the Disk seam (ENOSPC, EIO, a crash at every
// step of a rotation): nothing durable is lost and nothing is deleted.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <set>

#include "wirefit/proto/byte_io.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/server/disk.hpp"
#include "wirefit/server/experience_log.hpp"

namespace wirefit::server {
namespace {

struct Read {
  std::vector<std::uint64_t> indices, numbers;
  std::vector<std::uint32_t> clients;
  std::vector<double> rewards;
  std::vector<bool> terminal;
  ExperienceLog::Visitor visitor() {
    return [this](std::uint64_t i, std::uint32_t client, std::uint64_t number, const ExperienceView& e) {
      indices.push_back(i);
      clients.push_back(client);
      numbers.push_back(number);
      rewards.push_back(e.reward);
      terminal.push_back(e.terminal);
      EXPECT_EQ(e.state.size(), 3u);
      EXPECT_EQ(e.state[1], static_cast<double>(i) * 0.5);
      EXPECT_EQ(e.action[0], -0.25);
    };
  }
};

std::string fresh(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("wirefit-log-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

const std::size_t kRecord = ExperienceLog::record_size(3, 1);

bool append(ExperienceLog& log, std::uint64_t i) {
  const std::vector<double> s{0.0, static_cast<double>(i) * 0.5, 1.0}, a{-0.25};
  return log.append(i, 7, 100 + i, {s, a, s, static_cast<double>(i), i % 7 == 0});
}

void write(const std::string& dir, std::uint64_t from, std::uint64_t to, std::uint64_t rotate = 1000) {
  LogRestore r;
  Read ignore;
  ExperienceLog log(dir, 3, 1, rotate, r, ignore.visitor());
  for (std::uint64_t i = from; i < to; ++i) ASSERT_TRUE(append(log, i));
  ASSERT_TRUE(log.flush());
  EXPECT_EQ(log.durable(), r.records + (to - from));
}

LogRestore open_log(const std::string& dir, Read& read, std::uint64_t rotate = 1000) {
  LogRestore r;
  ExperienceLog log(dir, 3, 1, rotate, r, read.visitor());
  return r;
}

std::vector<std::uint8_t> bytes_of(const std::string& path) {
  std::vector<std::uint8_t> b;
  EXPECT_TRUE(read_file(path, b));
  return b;
}

void put(const std::string& path, const std::vector<std::uint8_t>& b) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

TEST(ExperienceLog, RoundTripsEveryRecordWithItsClientNumberingInOrder) {
  const std::string dir = fresh("roundtrip");
  write(dir, 0, 50);
  write(dir, 50, 60);  // reopened: appends after what is there
  Read read;
  const LogRestore r = open_log(dir, read);
  ASSERT_EQ(r.records, 60u);
  EXPECT_EQ(r.next_index, 60u);
  EXPECT_FALSE(r.torn);
  EXPECT_EQ(r.damaged_records, 0u);
  EXPECT_TRUE(r.set_aside.empty());
  ASSERT_EQ(r.clients.size(), 1u);
  using Ranges = std::vector<std::pair<std::uint64_t, std::uint64_t>>;
  EXPECT_EQ(r.clients.at(7), (Ranges{{100, 160}}));  // the client's numbers, as ranges
  for (std::uint64_t i = 0; i < 60; ++i) {
    EXPECT_EQ(read.indices[i], i);
    EXPECT_EQ(read.clients[i], 7u);
    EXPECT_EQ(read.numbers[i], 100 + i);
    EXPECT_EQ(read.rewards[i], static_cast<double>(i));
    EXPECT_EQ(read.terminal[i], i % 7 == 0);
  }
}

TEST(ExperienceLog, ATornLastRecordIsCutOffReportedAndAppendingContinues) {
  const std::string dir = fresh("torn");
  write(dir, 0, 20);
  const auto path = dir + "/experiences.log";
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 5);  // a crash inside the last record
  {
    Read read;
    const LogRestore r = open_log(dir, read);
    EXPECT_EQ(r.records, 19u);
    EXPECT_TRUE(r.torn);
    EXPECT_EQ(r.torn_bytes, kRecord - 5);
    EXPECT_EQ(r.next_index, 19u);
  }
  write(dir, 19, 25);
  Read read;
  const LogRestore r = open_log(dir, read);
  EXPECT_EQ(r.records, 25u);
  EXPECT_FALSE(r.torn);
}

TEST(ExperienceLog, ADamagedRecordIsSkippedAndEveryRecordAfterItRestored) {
  const std::string dir = fresh("damaged");
  write(dir, 0, 1000);
  const auto path = dir + "/experiences.log";
  auto b = bytes_of(path);
  b[ExperienceLog::kHeaderSize + 10 * kRecord + 20] ^= 0x40;  // one flipped byte in record 10
  put(path, b);
  for (int pass = 0; pass < 2; ++pass) {  // and the file is left as it was: the next open finds the same
    Read read;
    const LogRestore r = open_log(dir, read);
    EXPECT_EQ(r.records, 999u);
    EXPECT_EQ(r.damaged_records, 1u);
    EXPECT_FALSE(r.torn);
    EXPECT_EQ(read.indices[9], 9u);
    EXPECT_EQ(read.indices[10], 11u);
    EXPECT_EQ(read.indices.back(), 999u);
    EXPECT_EQ(std::filesystem::file_size(path), ExperienceLog::kHeaderSize + 1000 * kRecord);
  }
}

TEST(ExperienceLog, AHeaderCutAtEveryLengthIsRepairedAndLaterRecordsSurvive) {
  for (std::size_t length = 0; length < ExperienceLog::kHeaderSize; ++length) {
    const std::string dir = fresh("header-" + std::to_string(length));
    write(dir, 0, 3);
    const auto path = dir + "/experiences.log";
    std::filesystem::resize_file(path, length);
    {
      Read read;
      const LogRestore r = open_log(dir, read);
      EXPECT_TRUE(r.header_repaired) << length;
      EXPECT_EQ(r.records, 0u);
      // What was there is kept aside, not deleted (an empty file has nothing to keep).
      EXPECT_EQ(r.set_aside.size(), length > 0 ? 1u : 0u) << length;
      for (const auto& f : r.set_aside) EXPECT_EQ(std::filesystem::file_size(f), length);
    }
    write(dir, 0, 500);
    Read read;
    const LogRestore r = open_log(dir, read);
    EXPECT_EQ(r.records, 500u) << length;
    EXPECT_FALSE(r.header_repaired);
  }
}

TEST(ExperienceLog, ADamagedHeaderIsRewrittenFromTheSessionsShapeAndNoRecordIsLost) {
  const std::string dir = fresh("bad-header");
  write(dir, 0, 40);
  const auto path = dir + "/experiences.log";
  auto b = bytes_of(path);
  b[1] ^= 0xff;  // the magic
  b[6] = 99;     // the state size
  put(path, b);
  Read read;
  const LogRestore r = open_log(dir, read);
  EXPECT_TRUE(r.header_repaired);
  EXPECT_EQ(r.records, 40u);
  ASSERT_EQ(r.set_aside.size(), 1u);
  EXPECT_EQ(bytes_of(r.set_aside[0]), b);  // the damaged original, kept
  Read again;
  EXPECT_EQ(open_log(dir, again).records, 40u);
}

TEST(ExperienceLog, RotationBoundsTheLogAndKeepsTheNewest) {
  const std::string dir = fresh("rotate");
  write(dir, 0, 25, 10);
  EXPECT_TRUE(std::filesystem::exists(dir + "/experiences.log.1"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/experiences.log.new"));
  Read read;
  const LogRestore r = open_log(dir, read, 10);
  EXPECT_EQ(r.records, 15u);  // .1 holds 10..19, the current file 20..24
  EXPECT_EQ(read.indices.front(), 10u);
  EXPECT_EQ(r.next_index, 25u);
}

TEST(ExperienceLog, AMissingFileLosesOnlyWhatWasInIt) {
  const std::string dir = fresh("missing");
  write(dir, 0, 25, 10);  // .1: 10..19, current: 20..24
  std::filesystem::remove(dir + "/experiences.log");
  {
    Read read;
    const LogRestore r = open_log(dir, read, 10);
    EXPECT_EQ(r.records, 10u);  // .1 is all there is
    EXPECT_EQ(read.indices.front(), 10u);
    EXPECT_EQ(r.next_index, 20u);
  }
  std::filesystem::remove(dir + "/experiences.log.1");
  write(dir, 20, 23, 10);
  Read read;
  const LogRestore r = open_log(dir, read, 10);
  EXPECT_EQ(r.records, 3u);  // 10..19 went with .1; the log goes on
}

TEST(ExperienceLog, ALogOfAnotherShapeIsMovedAsideNotDeleted) {
  const std::string dir = fresh("shape");
  write(dir, 0, 3);
  const auto before = bytes_of(dir + "/experiences.log");
  LogRestore r;
  ExperienceLog log(dir, 4, 1, 10, r, [](std::uint64_t, std::uint32_t, std::uint64_t, const ExperienceView&) {});
  EXPECT_EQ(r.records, 0u);
  ASSERT_EQ(r.set_aside.size(), 1u);
  EXPECT_NE(r.set_aside[0].find("unreadable"), std::string::npos);
  EXPECT_EQ(bytes_of(r.set_aside[0]), before);
}

TEST(ExperienceLog, AVersion1LogIsReadAndRewrittenAsVersion2) {
  const std::string dir = fresh("v1");
  std::vector<std::uint8_t> b;
  ByteWriter w(b);
  w.u32(0x4c585746);
  w.u16(1);
  w.u16(3);
  w.u16(1);
  w.u16(0);
  w.u32(0);
  for (std::uint64_t i = 0; i < 5; ++i) {
    std::vector<std::uint8_t> record;
    ByteWriter rw(record);
    rw.u64(i);
    const std::vector<double> s{0.0, static_cast<double>(i) * 0.5, 1.0}, a{-0.25};
    proto::append_experience_record(record, 3, 1, {s, a, s, static_cast<double>(i), false});
    rw.u32(crc32_of(record));
    b.insert(b.end(), record.begin(), record.end());
  }
  put(dir + "/experiences.log", b);
  Read read;
  const LogRestore r = open_log(dir, read);
  EXPECT_EQ(r.records, 5u);
  EXPECT_FALSE(r.header_repaired);
  EXPECT_EQ(read.clients, std::vector<std::uint32_t>(5, 0));
  write(dir, 5, 8);  // appends version 2 records after the converted ones
  Read again;
  EXPECT_EQ(open_log(dir, again).records, 8u);
  EXPECT_EQ(again.numbers.back(), 107u);
}

// A disk that fails on demand: every operation from number `crash_at` on (a crash: nothing after it
// reaches the disk), or writes with `write_errno` while it is set.
class FaultyDisk final : public Disk {
 public:
  long operations = 0;
  long crash_at = -1;
  int write_errno = 0, fsync_errno = 0;
  bool failed(int error = EIO) {
    if (crash_at >= 0 && operations++ >= crash_at) return errno = error, true;
    return false;
  }
  int open(const char* p, int f, int m) override { return failed() ? -1 : Disk::open(p, f, m); }
  ssize_t write(int fd, const void* d, std::size_t n) override {
    if (failed()) return -1;
    if (write_errno != 0) return errno = write_errno, -1;
    return Disk::write(fd, d, n);
  }
  int fsync(int fd) override {
    if (failed()) return -1;
    if (fsync_errno != 0) return errno = fsync_errno, -1;
    return Disk::fsync(fd);
  }
  int ftruncate(int fd, off_t n) override { return failed() ? -1 : Disk::ftruncate(fd, n); }
  int rename(const char* a, const char* b) override { return failed() ? -1 : Disk::rename(a, b); }
  int unlink(const char* p) override { return failed() ? -1 : Disk::unlink(p); }
};

struct DiskGuard {
  explicit DiskGuard(Disk& d) { set_disk(&d); }
  ~DiskGuard() { set_disk(nullptr); }
};

TEST(ExperienceLogFaults, AFullDiskKeepsTheRecordsAndWritesThemWhenThereIsRoomAgain) {
  const std::string dir = fresh("enospc");
  FaultyDisk d;
  DiskGuard guard(d);
  {
    LogRestore r;
    Read ignore;
    ExperienceLog log(dir, 3, 1, 1000, r, ignore.visitor());
    for (std::uint64_t i = 0; i < 30; ++i) ASSERT_TRUE(append(log, i));
    d.write_errno = ENOSPC;
    EXPECT_FALSE(log.flush());
    EXPECT_TRUE(log.failing());
    EXPECT_EQ(log.last_errno(), ENOSPC);
    EXPECT_EQ(log.durable(), 0u);
    for (std::uint64_t i = 30; i < 40; ++i) ASSERT_TRUE(append(log, i));
    EXPECT_FALSE(log.flush());
    EXPECT_GE(log.errors(), 2u);
    d.write_errno = 0;  // space freed
    EXPECT_TRUE(log.flush());
    EXPECT_FALSE(log.failing());
    EXPECT_EQ(log.durable(), 40u);
  }
  set_disk(nullptr);
  Read read;
  const LogRestore r = open_log(dir, read);
  EXPECT_EQ(r.records, 40u);
  for (std::uint64_t i = 0; i < 40; ++i) EXPECT_EQ(read.indices[i], i);
}

TEST(ExperienceLogFaults, AFailedFsyncMakesNothingDurableAndIsRetried) {
  const std::string dir = fresh("eio");
  FaultyDisk d;
  DiskGuard guard(d);
  LogRestore r;
  Read ignore;
  ExperienceLog log(dir, 3, 1, 1000, r, ignore.visitor());
  for (std::uint64_t i = 0; i < 5; ++i) ASSERT_TRUE(append(log, i));
  d.fsync_errno = EIO;
  EXPECT_FALSE(log.flush());
  EXPECT_EQ(log.durable(), 0u);
  EXPECT_EQ(log.last_errno(), EIO);
  d.fsync_errno = 0;
  EXPECT_TRUE(log.flush());
  EXPECT_EQ(log.durable(), 5u);
}

TEST(ExperienceLogFaults, TheBufferOfAFailingDiskIsBoundedAndRefusalsCounted) {
  const std::string dir = fresh("bound");
  FaultyDisk d;
  DiskGuard guard(d);
  LogRestore r;
  Read ignore;
  ExperienceLog log(dir, 3, 1, 1000, r, ignore.visitor(), 10 * kRecord);
  d.write_errno = ENOSPC;
  std::uint64_t taken = 0;
  for (std::uint64_t i = 0; i < 25; ++i) {
    taken += append(log, i) ? 1 : 0;
    log.flush();
  }
  EXPECT_EQ(taken, 10u);
  EXPECT_EQ(log.refused(), 15u);
}

TEST(ExperienceLogFaults, ACrashAtEveryStepOfARotationLeavesARestorableLog) {
  // 10 records durable in a full file (rotate after 10), then 5 more whose commit rotates; the crash
  // comes at disk operation k of that commit, for every k until the commit completes without one.
  for (long k = 0;; ++k) {
    const std::string dir = fresh("crash-" + std::to_string(k));
    write(dir, 0, 10, 10);
    FaultyDisk d;
    bool completed = false;
    {
      DiskGuard guard(d);
      LogRestore r;
      Read ignore;
      ExperienceLog log(dir, 3, 1, 10, r, ignore.visitor());
      for (std::uint64_t i = 10; i < 15; ++i) ASSERT_TRUE(append(log, i));
      d.operations = 0;
      d.crash_at = k;
      completed = log.flush();
    }  // the destructor's flush fails too: the process is gone
    Read read;
    LogRestore r;
    ASSERT_NO_THROW(r = open_log(dir, read, 10)) << "crash at operation " << k;
    EXPECT_GE(r.records, completed ? 15u : 10u) << k;
    const std::set<std::uint64_t> unique(read.indices.begin(), read.indices.end());
    EXPECT_EQ(unique.size(), read.indices.size()) << k;
    for (std::uint64_t i = 0; i < 10; ++i) EXPECT_TRUE(unique.count(i)) << "record " << i << ", crash at " << k;
    EXPECT_FALSE(std::filesystem::exists(dir + "/experiences.log.new")) << k;
    write(dir, 15, 20, 10);  // and it goes on
    if (completed) break;
    ASSERT_LT(k, 50);
  }
}

}  // namespace
}  // namespace wirefit::server
