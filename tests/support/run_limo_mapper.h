#ifndef LIMO_TESTS_SUPPORT_RUN_LIMO_MAPPER_H_
#define LIMO_TESTS_SUPPORT_RUN_LIMO_MAPPER_H_

// Test support: runs the limo-mapper binary (LIMO_MAPPER_BIN, defined by the test's CMake
// target) with arguments through the shell, collecting stdout and stderr together.

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace tests {

struct CommandOutcome {
  int exit_code = -1;  // -1 when the process did not exit normally
  std::string output;  // stdout and stderr together
};

inline CommandOutcome RunCommand(const std::string& command_line) {
  CommandOutcome outcome;
  FILE* pipe = popen((command_line + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return outcome;
  std::array<char, 4096> buffer{};
  std::size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    outcome.output.append(buffer.data(), n);
  }
  const int status = pclose(pipe);
  outcome.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return outcome;
}

#ifdef LIMO_MAPPER_BIN
inline CommandOutcome RunLimoMapper(const std::string& arguments) {
  return RunCommand(std::string(LIMO_MAPPER_BIN) + " " + arguments);
}
#endif

}  // namespace tests

#endif  // LIMO_TESTS_SUPPORT_RUN_LIMO_MAPPER_H_
