// app/atomic_file.h: temporary names the program made, never a planted symlink followed, and
// a start-up clean-up that removes only those names.

#include "app/atomic_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "tests/support/test_files.h"

namespace app {
namespace {

namespace fs = std::filesystem;

std::string FreshDir(const std::string& name) { return tests::FreshTestDir("atomic_file", name); }

using tests::Listing;
using tests::ReadText;
using tests::WriteText;

bool WriteHello(std::FILE* f) { return std::fputs("hello\n", f) >= 0; }

TEST(AtomicFile, WritesThroughAFreshNameAndLeavesNoTemporary) {
  const std::string dir = FreshDir("fresh");
  std::string error;
  ASSERT_TRUE(WriteFileAtomically(dir + "/trajectory.txt", WriteHello, &error)) << error;
  EXPECT_EQ(ReadText(dir + "/trajectory.txt"), "hello\n");
  EXPECT_EQ(Listing(dir), (std::set<std::string>{"trajectory.txt"}));
  EXPECT_EQ(fs::status(dir + "/trajectory.txt").permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read |
                fs::perms::others_read);
}

TEST(AtomicFile, APlantedSymlinkIsReplacedNotFollowed) {
  const std::string dir = FreshDir("symlink");
  const std::string victim = dir + "/victim";
  WriteText(victim, "precious\n");
  // The old fixed temporary names and the target itself, all pointing at the victim.
  for (const char* name : {"trajectory.txt.tmp", "truth.txt.tmp", "trajectory.txt"}) {
    ASSERT_EQ(symlink(victim.c_str(), (dir + "/" + name).c_str()), 0) << name;
  }
  std::string error;
  ASSERT_TRUE(WriteFileAtomically(dir + "/trajectory.txt", WriteHello, &error)) << error;
  EXPECT_EQ(ReadText(victim), "precious\n");
  EXPECT_FALSE(fs::is_symlink(dir + "/trajectory.txt"));
  EXPECT_EQ(ReadText(dir + "/trajectory.txt"), "hello\n");
}

TEST(AtomicFile, AFailedWriteLeavesTheOldFileAndNoTemporary) {
  const std::string dir = FreshDir("failed");
  WriteText(dir + "/map.png", "old\n");
  std::string error;
  errno = 0;
  EXPECT_FALSE(WriteFileAtomically(
      dir + "/map.png",
      [](std::FILE*) {
        errno = ENOSPC;
        return false;
      },
      &error));
  EXPECT_NE(error.find("cannot write " + dir + "/map.png"), std::string::npos) << error;
  EXPECT_NE(error.find(std::strerror(ENOSPC)), std::string::npos) << error;
  EXPECT_EQ(ReadText(dir + "/map.png"), "old\n");
  EXPECT_EQ(Listing(dir), (std::set<std::string>{"map.png"}));
}

TEST(AtomicFile, OwnTemporaryNamesHaveOneShape) {
  EXPECT_TRUE(IsOwnTemporaryName(".map.pgm.tmp.a1B2c3"));
  EXPECT_TRUE(IsOwnTemporaryName(".map-b.pgm.tmp.XXXXXX"));
  EXPECT_TRUE(IsOwnTemporaryName(".trajectory.txt.tmp.000000"));
  EXPECT_TRUE(IsOwnTemporaryName(".truth.txt.tmp.zzzzzz"));
  for (const char* name : {"thesis.tmp.docx", "notes.tmpl", "x.tmpdir", "trajectory.txt.tmp",
                           ".notes.txt.tmp.abcdef", ".map.pgm.tmp.abc", ".map.pgm.tmp.abcdefg",
                           ".map.pgm.tmp.abc-ef", "map.pgm.tmp.abcdef", ".map.pgm.tmpabcdef"}) {
    EXPECT_FALSE(IsOwnTemporaryName(name)) << name;
  }
}

TEST(AtomicFile, CleanUpRemovesOnlyItsOwnLeftovers) {
  const std::string dir = FreshDir("cleanup");
  const std::set<std::string> owners = {"thesis.tmp.docx", "notes.tmpl", "trajectory.txt.tmp",
                                        ".notes.txt.tmp.abcdef", "map.yaml"};
  for (const std::string& name : owners) WriteText(dir + "/" + name, "mine\n");
  fs::create_directories(dir + "/x.tmpdir");
  fs::create_directories(dir + "/.map.png.tmp.qwerty");  // a folder of the shape: not ours
  WriteText(dir + "/elsewhere", "target\n");
  ASSERT_EQ(symlink((dir + "/elsewhere").c_str(), (dir + "/.map.yaml.tmp.linkkk").c_str()), 0);
  for (const char* ours : {".map.pgm.tmp.a1B2c3", ".trajectory.txt.tmp.Zz09Aa"}) {
    WriteText(dir + "/" + ours, "partial");
  }
  EXPECT_EQ(RemoveOwnTemporaries(dir), 2);
  std::set<std::string> expected = owners;
  expected.insert({"x.tmpdir", ".map.png.tmp.qwerty", "elsewhere", ".map.yaml.tmp.linkkk"});
  EXPECT_EQ(Listing(dir), expected);
  EXPECT_EQ(ReadText(dir + "/elsewhere"), "target\n");
  EXPECT_EQ(RemoveOwnTemporaries(dir + "/missing"), 0);
}

}  // namespace
}  // namespace app
