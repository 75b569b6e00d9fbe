#ifndef LIMO_TESTS_SUPPORT_TEST_FILES_H_
#define LIMO_TESTS_SUPPORT_TEST_FILES_H_

// Test support: small whole-file reads and writes and folder listings for the tests of the
// file-handling code (app/atomic_file.h, app/map_archive.h). Test code only: allocates freely.

#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>

namespace tests {

#ifdef LIMO_TEST_TMP_DIR  // defined for every limo_test() target
// A new empty folder LIMO_TEST_TMP_DIR/<suite>/<name> (removed first when it exists).
inline std::string FreshTestDir(const std::string& suite, const std::string& name) {
  const std::string dir = std::string(LIMO_TEST_TMP_DIR) + "/" + suite + "/" + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}
#endif

inline void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// The names in `dir` (not recursive).
inline std::set<std::string> Listing(const std::string& dir) {
  std::set<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    names.insert(entry.path().filename().string());
  }
  return names;
}

}  // namespace tests

#endif  // LIMO_TESTS_SUPPORT_TEST_FILES_H_
