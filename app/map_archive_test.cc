// app/map_archive.h: map generations moved whole into maps/, never lost, never twice, with a
// bounded retention.

#include "app/map_archive.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "tests/support/test_files.h"

namespace app {
namespace {

namespace fs = std::filesystem;

std::string FreshDir() {
  return tests::FreshTestDir("map_archive",
                             ::testing::UnitTest::GetInstance()->current_test_info()->name());
}

using tests::Listing;
using tests::ReadText;
using tests::WriteText;

// A generation's files, each holding `tag`.
void WriteGeneration(const std::string& dir, const std::string& tag) {
  for (const char* name : {"map.yaml", "map.pgm", "map.png", "trajectory.txt"}) {
    WriteText(dir + "/" + name, tag + " " + name);
  }
}

TEST(MapArchive, MovesTheGenerationWholeAndLeavesTheOwnersFiles) {
  const std::string dir = FreshDir();
  WriteGeneration(dir, "first");
  WriteText(dir + "/thesis.tmp.docx", "mine");
  WriteText(dir + "/recording-20261224-101500-000.lmlog", "rec");
  MapArchiveResult result;
  std::string error;
  ASSERT_TRUE(ArchiveMapGeneration(dir, 5, &result, &error)) << error;
  EXPECT_EQ(result.files, 4);
  EXPECT_FALSE(result.already_archived);
  ASSERT_FALSE(result.folder.empty());
  EXPECT_EQ(fs::path(result.folder).parent_path(), fs::path(dir + "/maps"));
  EXPECT_TRUE(IsArchiveFolderName(fs::path(result.folder).filename().string())) << result.folder;
  EXPECT_EQ(Listing(result.folder),
            (std::set<std::string>{"map.yaml", "map.pgm", "map.png", "trajectory.txt"}));
  EXPECT_EQ(ReadText(result.folder + "/map.pgm"), "first map.pgm");
  EXPECT_EQ(Listing(dir), (std::set<std::string>{"maps", "thesis.tmp.docx",
                                                 "recording-20261224-101500-000.lmlog"}));
  // Nothing to archive: nothing happens.
  ASSERT_TRUE(ArchiveMapGeneration(dir, 5, &result, &error)) << error;
  EXPECT_TRUE(result.folder.empty());
  EXPECT_EQ(Listing(dir + "/maps").size(), 1u);
}

TEST(MapArchive, GenerationsOfOneSecondGetTheirOwnFolders) {
  const std::string dir = FreshDir();
  std::set<std::string> folders;
  for (int i = 0; i < 3; ++i) {
    WriteGeneration(dir, "gen" + std::to_string(i));
    MapArchiveResult result;
    std::string error;
    ASSERT_TRUE(ArchiveMapGeneration(dir, 10, &result, &error)) << error;
    folders.insert(result.folder);
    EXPECT_EQ(ReadText(result.folder + "/trajectory.txt"),
              "gen" + std::to_string(i) + " trajectory.txt");
  }
  EXPECT_EQ(folders.size(), 3u);
}

TEST(MapArchive, AnInterruptedArchiveIsNotMadeTwice) {
  const std::string dir = FreshDir();
  WriteGeneration(dir, "once");
  // As if a run had renamed the archive into place and died before the unlinks.
  const std::string earlier = dir + "/maps/20261224-101500";
  fs::create_directories(earlier);
  for (const char* name : {"map.yaml", "map.pgm", "map.png", "trajectory.txt"}) {
    ASSERT_EQ(link((dir + "/" + name).c_str(), (earlier + "/" + name).c_str()), 0);
  }
  // And a temporary folder of a run that died before its rename.
  fs::create_directories(dir + "/maps/.archive.tmp.AbC123");
  WriteText(dir + "/maps/.archive.tmp.AbC123/map.yaml", "partial");
  MapArchiveResult result;
  std::string error;
  ASSERT_TRUE(ArchiveMapGeneration(dir, 10, &result, &error)) << error;
  EXPECT_TRUE(result.already_archived);
  EXPECT_EQ(result.folder, earlier);
  EXPECT_EQ(Listing(dir + "/maps"), (std::set<std::string>{"20261224-101500"}));
  EXPECT_EQ(Listing(dir), (std::set<std::string>{"maps"}));
}

TEST(MapArchive, RetentionRemovesTheOldestNeverTheNewest) {
  const std::string dir = FreshDir();
  fs::create_directories(dir + "/maps");
  for (const char* old : {"20250101-000000", "20250101-000000-2", "20250102-000000"}) {
    fs::create_directories(dir + "/maps/" + old);
    WriteText(dir + "/maps/" + old + "/map.yaml", old);
  }
  fs::create_directories(dir + "/maps/my-notes");  // not an archive name: never touched
  WriteGeneration(dir, "now");
  MapArchiveResult result;
  std::string error;
  ASSERT_TRUE(ArchiveMapGeneration(dir, 2, &result, &error)) << error;
  EXPECT_EQ(result.pruned, 2);
  EXPECT_EQ(Listing(dir + "/maps"),
            (std::set<std::string>{"20250102-000000", fs::path(result.folder).filename().string(),
                                   "my-notes"}));
  // keep = 1 keeps only the one just made, even when it is not the newest by name.
  fs::create_directories(dir + "/maps/29991231-235959");
  WriteGeneration(dir, "later");
  ASSERT_TRUE(ArchiveMapGeneration(dir, 1, &result, &error)) << error;
  EXPECT_TRUE(fs::exists(result.folder));
  EXPECT_EQ(ReadText(result.folder + "/map.yaml"), "later map.yaml");
  EXPECT_FALSE(ArchiveMapGeneration(dir, 0, &result, &error));
  EXPECT_NE(error.find("at least 1"), std::string::npos) << error;
}

TEST(MapArchive, SymlinksAndFoldersOfMapNamesAreLeftAlone) {
  const std::string dir = FreshDir();
  WriteText(dir + "/precious", "keep me");
  ASSERT_EQ(symlink((dir + "/precious").c_str(), (dir + "/map.yaml").c_str()), 0);
  fs::create_directories(dir + "/trajectory.txt");
  WriteText(dir + "/map.pgm", "image");
  MapArchiveResult result;
  std::string error;
  ASSERT_TRUE(ArchiveMapGeneration(dir, 3, &result, &error)) << error;
  EXPECT_EQ(result.files, 1);
  EXPECT_EQ(Listing(result.folder), (std::set<std::string>{"map.pgm"}));
  EXPECT_TRUE(fs::is_symlink(dir + "/map.yaml"));
  EXPECT_TRUE(fs::is_directory(dir + "/trajectory.txt"));
  EXPECT_EQ(ReadText(dir + "/precious"), "keep me");
}

TEST(MapArchive, AFailureUnlinksNothing) {
  const std::string dir = FreshDir();
  WriteGeneration(dir, "safe");
  WriteText(dir + "/maps", "a file where the archive folder goes");
  MapArchiveResult result;
  std::string error;
  EXPECT_FALSE(ArchiveMapGeneration(dir, 3, &result, &error));
  EXPECT_NE(error.find(dir + "/maps"), std::string::npos) << error;
  EXPECT_EQ(ReadText(dir + "/map.pgm"), "safe map.pgm");
  EXPECT_EQ(Listing(dir).size(), 5u);
}

TEST(MapArchive, ArchiveNames) {
  EXPECT_TRUE(IsArchiveFolderName("20261224-101500"));
  EXPECT_TRUE(IsArchiveFolderName("20261224-101500-2"));
  EXPECT_TRUE(IsArchiveFolderName("20261224-101500-9999"));
  for (const char* name :
       {"20261224-101500-0", "20261224-101500-01", "20261224-101500-10000", "20261224-10150",
        "2026122x-101500", "20261224_101500", "maps", ".archive.tmp.abcdef", "20261224-101500-"}) {
    EXPECT_FALSE(IsArchiveFolderName(name)) << name;
  }
}

}  // namespace
}  // namespace app
