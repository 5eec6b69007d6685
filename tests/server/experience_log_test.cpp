// The server's experience log: round trip, a torn last record after a crash,
// damage, rotation, and a log of another shape.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "wirefit/server/experience_log.hpp"

namespace wirefit::server {
namespace {

struct Read {
  std::vector<std::uint64_t> indices;
  std::vector<double> rewards;
  std::vector<bool> terminal;
  ExperienceLog::Visitor visitor() {
    return [this](std::uint64_t i, const ExperienceView& e) {
      indices.push_back(i);
      rewards.push_back(e.reward);
      terminal.push_back(e.terminal);
      EXPECT_EQ(e.state.size(), 3u);
      EXPECT_EQ(e.state[1], static_cast<double>(i) * 0.5);
      EXPECT_EQ(e.action[0], -0.25);
    };
  }
};

std::string fresh(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("wirefit-log-" + name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

void write(const std::string& dir, std::uint64_t from, std::uint64_t to, std::uint64_t rotate = 1000) {
  LogRestore r;
  Read ignore;
  ExperienceLog log(dir, 3, 1, rotate, r, ignore.visitor());
  for (std::uint64_t i = from; i < to; ++i) {
    const std::vector<double> s{0.0, static_cast<double>(i) * 0.5, 1.0}, a{-0.25};
    ASSERT_TRUE(log.append(i, {s, a, s, static_cast<double>(i), i % 7 == 0}));
  }
  ASSERT_TRUE(log.flush());
  EXPECT_EQ(log.flushed(), to - from);
}

TEST(ExperienceLog, RoundTripsEveryRecordInOrder) {
  const std::string dir = fresh("roundtrip");
  write(dir, 0, 50);
  write(dir, 50, 60);  // reopened: appends after what is there
  LogRestore r;
  Read read;
  ExperienceLog log(dir, 3, 1, 1000, r, read.visitor());
  ASSERT_EQ(r.records, 60u);
  EXPECT_EQ(r.next_index, 60u);
  EXPECT_FALSE(r.torn);
  for (std::uint64_t i = 0; i < 60; ++i) {
    EXPECT_EQ(read.indices[i], i);
    EXPECT_EQ(read.rewards[i], static_cast<double>(i));
    EXPECT_EQ(read.terminal[i], i % 7 == 0);
  }
}

TEST(ExperienceLog, ATornLastRecordIsCutOffReportedAndAppendingContinues) {
  const std::string dir = fresh("torn");
  write(dir, 0, 20);
  const auto path = dir + "/experiences.log";
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size - 5);  // a crash in the middle of the last record
  {
    LogRestore r;
    Read read;
    ExperienceLog log(dir, 3, 1, 1000, r, read.visitor());
    EXPECT_EQ(r.records, 19u);
    EXPECT_TRUE(r.torn);
    EXPECT_EQ(r.torn_bytes, ExperienceLog::record_size(3, 1) - 5);
    EXPECT_EQ(r.next_index, 19u);
  }
  write(dir, 19, 25);
  LogRestore r;
  Read read;
  ExperienceLog log(dir, 3, 1, 1000, r, read.visitor());
  EXPECT_EQ(r.records, 25u);
  EXPECT_FALSE(r.torn);
}

TEST(ExperienceLog, ADamagedRecordEndsTheGoodPart) {
  const std::string dir = fresh("damaged");
  write(dir, 0, 10);
  const auto path = dir + "/experiences.log";
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(ExperienceLog::kHeaderSize + 6 * ExperienceLog::record_size(3, 1) + 20));
    f.put('\x7f');
  }
  LogRestore r;
  Read read;
  ExperienceLog log(dir, 3, 1, 1000, r, read.visitor());
  EXPECT_EQ(r.records, 6u);
  EXPECT_TRUE(r.torn);
  EXPECT_EQ(r.torn_bytes, 4 * ExperienceLog::record_size(3, 1));
}

TEST(ExperienceLog, RotationBoundsTheLogAndKeepsTheNewest) {
  const std::string dir = fresh("rotate");
  write(dir, 0, 25, 10);
  EXPECT_TRUE(std::filesystem::exists(dir + "/experiences.log.1"));
  LogRestore r;
  Read read;
  ExperienceLog log(dir, 3, 1, 10, r, read.visitor());
  EXPECT_EQ(r.records, 15u);  // .1 holds 10..19, the current file 20..24
  EXPECT_EQ(read.indices.front(), 10u);
  EXPECT_EQ(r.next_index, 25u);
}

TEST(ExperienceLog, ALogOfAnotherShapeIsRefused) {
  const std::string dir = fresh("shape");
  write(dir, 0, 3);
  LogRestore r;
  EXPECT_THROW(ExperienceLog(dir, 4, 1, 10, r, [](std::uint64_t, const ExperienceView&) {}), std::runtime_error);
}

}  // namespace
}  // namespace wirefit::server
