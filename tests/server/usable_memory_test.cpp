// The memory budget's default follows the control group's limit (ServerOptions::memory): cgroup
// v2 and v1 layouts built in a temporary directory, limits on the group itself and on a parent.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "wirefit/server/usable_memory.hpp"

namespace wirefit::server {
namespace {

namespace fs = std::filesystem;

class CgroupTree : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("wirefit-cgroup-" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  void write(const fs::path& relative, const std::string& text) {
    fs::create_directories((root_ / relative).parent_path());
    std::ofstream(root_ / relative) << text;
  }
  std::optional<std::size_t> limit(const std::string& self) {
    write("self", self);
    return cgroup_memory_limit(root_ / "fs", root_ / "self");
  }
  fs::path root_;
};

TEST_F(CgroupTree, Version2TakesTheLowestOfTheGroupAndItsParents) {
  write("fs/system.slice/wirefit.service/memory.max", "max\n");
  EXPECT_FALSE(limit("0::/system.slice/wirefit.service\n").has_value());
  write("fs/system.slice/memory.max", "2147483648\n");
  EXPECT_EQ(limit("0::/system.slice/wirefit.service\n"), std::size_t{2} << 30);
  write("fs/system.slice/wirefit.service/memory.max", "1073741824\n");
  EXPECT_EQ(limit("0::/system.slice/wirefit.service\n"), std::size_t{1} << 30);
  // A container sees its own group as the root.
  write("fs/memory.max", "536870912\n");
  EXPECT_EQ(limit("0::/\n"), std::size_t{512} << 20);
}

TEST_F(CgroupTree, Version1ReadsTheMemoryControllersLimit) {
  write("fs/memory/docker/abc/memory.limit_in_bytes", "9223372036854771712\n");  // v1's "unlimited"
  EXPECT_FALSE(limit("4:memory:/docker/abc\n0::/\n").has_value());
  write("fs/memory/docker/abc/memory.limit_in_bytes", "1073741824\n");
  EXPECT_EQ(limit("5:cpu,cpuacct:/docker/abc\n4:memory:/docker/abc\n0::/\n"), std::size_t{1} << 30);
  EXPECT_EQ(limit("4:blkio,memory:/docker/abc\n"), std::size_t{1} << 30);
  EXPECT_FALSE(limit("4:memoryless:/docker/abc\n").has_value()) << "only the memory controller counts";
}

TEST_F(CgroupTree, NonsenseAndMissingFilesAreNoLimit) {
  EXPECT_FALSE(limit("").has_value());
  EXPECT_FALSE(limit("garbage\n0::/nowhere\n").has_value());
  write("fs/a/memory.max", "12abc\n");
  EXPECT_FALSE(limit("0::/a\n").has_value());
  write("fs/a/memory.max", "-5\n");
  EXPECT_FALSE(limit("0::/a\n").has_value());
  EXPECT_FALSE(cgroup_memory_limit(root_ / "fs", root_ / "no-such-file").has_value());
}

TEST(UsableMemory, IsNeverAboveThisMachinesAndNeverZero) {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  ASSERT_GT(pages, 0);
  EXPECT_LE(usable_memory(), static_cast<std::size_t>(pages) * static_cast<std::size_t>(page));
  EXPECT_GT(usable_memory(), 0u);
  if (const auto limit = cgroup_memory_limit()) EXPECT_LE(usable_memory(), *limit);
}

}  // namespace
}  // namespace wirefit::server
