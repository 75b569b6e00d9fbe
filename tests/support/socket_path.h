#ifndef LIMO_TESTS_SUPPORT_SOCKET_PATH_H_
#define LIMO_TESTS_SUPPORT_SOCKET_PATH_H_

// Test support: UNIX socket paths short enough for sun_path (107 bytes) wherever the build
// tree lies (a CI checkout can be deep): /tmp/limo-test-<uid>/<hash of tag>-<pid>.sock.

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>

namespace tests {

inline std::string ShortSocketDir() {
  const std::string dir = "/tmp/limo-test-" + std::to_string(getuid());
  std::filesystem::create_directories(dir);
  return dir;
}

// The path for the socket of `tag` in this process (the same on every call).
inline std::string ShortSocketPathFor(const std::string& tag) {
  char name[48];
  std::snprintf(name, sizeof(name), "/%016zx-%d.sock", std::hash<std::string>{}(tag),
                static_cast<int>(getpid()));
  return ShortSocketDir() + name;
}

// The same, with any old file there removed.
inline std::string ShortSocketPath(const std::string& tag) {
  const std::string path = ShortSocketPathFor(tag);
  std::filesystem::remove(path);
  return path;
}

}  // namespace tests

#endif  // LIMO_TESTS_SUPPORT_SOCKET_PATH_H_
