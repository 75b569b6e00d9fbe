// The command line as a user meets it: --help lists only subcommands that answer, bad
// arguments give exit code 2 and a message that names them.

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/run_limo_mapper.h"

namespace {

using Outcome = tests::CommandOutcome;
using tests::RunLimoMapper;

// The names listed in the "Subcommands:" section of CLI11's help text.
std::vector<std::string> ListedSubcommands(const std::string& help) {
  std::vector<std::string> names;
  std::istringstream lines(help);
  std::string line;
  bool in_section = false;
  while (std::getline(lines, line)) {
    if (line.rfind("Subcommands:", 0) == 0 || line.rfind("SUBCOMMANDS:", 0) == 0) {
      in_section = true;
      continue;
    }
    if (!in_section) continue;
    if (line.empty() || line[0] != ' ') break;
    std::istringstream words(line);
    std::string name;
    if (words >> name) names.push_back(name);
  }
  return names;
}

TEST(Cli, HelpExitsZeroAndNamesTheProgram) {
  const Outcome o = RunLimoMapper("--help");
  EXPECT_EQ(o.exit_code, 0) << o.output;
  EXPECT_NE(o.output.find("limo-mapper"), std::string::npos) << o.output;
}

TEST(Cli, NoArgumentsPrintsHelp) {
  const Outcome o = RunLimoMapper("");
  EXPECT_EQ(o.exit_code, 0);
  EXPECT_NE(o.output.find("Usage"), std::string::npos) << o.output;
}

TEST(Cli, VersionPrintsTheProjectVersion) {
  const Outcome o = RunLimoMapper("--version");
  EXPECT_EQ(o.exit_code, 0);
  EXPECT_NE(o.output.find(LIMO_VERSION), std::string::npos) << o.output;
}

TEST(Cli, UnknownOptionIsAUsageErrorThatNamesIt) {
  const Outcome o = RunLimoMapper("--no-such-option");
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.output.find("--no-such-option"), std::string::npos) << o.output;
}

TEST(Cli, UnknownSubcommandIsAUsageErrorThatNamesIt) {
  const Outcome o = RunLimoMapper("frobnicate");
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.output.find("frobnicate"), std::string::npos) << o.output;
}

// Every subcommand that --help lists answers its own --help.
TEST(Cli, EveryListedSubcommandAnswersHelp) {
  const Outcome help = RunLimoMapper("--help");
  for (const std::string& name : ListedSubcommands(help.output)) {
    const Outcome o = RunLimoMapper(name + " --help");
    EXPECT_EQ(o.exit_code, 0) << name << ": " << o.output;
    EXPECT_NE(o.output.find(name), std::string::npos) << name << ": " << o.output;
  }
}

}  // namespace
