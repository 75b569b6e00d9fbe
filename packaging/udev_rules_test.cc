// Checks packaging/60-limo-mapper.rules without udev: a small parser of the udev rules
// syntax (udev(7)) that knows every key and which operators each takes, wants balanced
// quotes and a LABEL for every GOTO, and then checks what the file is for: /dev/limo-lidar
// and /dev/limo-base each given by exactly one rule that matches a USB port path (ENV{ID_PATH}
// or KERNELS), on different ports, for group dialout. (`udevadm verify` appeared in systemd
// 254; Debian 12 has 252, so this runs everywhere and udevadm runs too where it can.)

#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace {

struct Assignment {
  std::string key;        // ENV, SYMLINK, ...
  std::string attribute;  // what is in braces, or empty
  std::string op;         // == != = += -= :=
  std::string value;      // without the quotes
};

struct Rule {
  int line = 0;  // first line of the rule in the file
  std::vector<Assignment> parts;
};

enum class Braces { kNone, kOptional, kRequired };
struct KeySpec {
  bool match = false;   // takes == and !=
  bool assign = false;  // takes = += -= :=
  Braces braces = Braces::kNone;
};

const std::map<std::string, KeySpec>& Keys() {
  static const std::map<std::string, KeySpec> keys = {
      {"ACTION", {true, false, Braces::kNone}},    {"DEVPATH", {true, false, Braces::kNone}},
      {"KERNEL", {true, false, Braces::kNone}},    {"KERNELS", {true, false, Braces::kNone}},
      {"NAME", {true, true, Braces::kNone}},       {"SYMLINK", {true, true, Braces::kNone}},
      {"SUBSYSTEM", {true, false, Braces::kNone}}, {"SUBSYSTEMS", {true, false, Braces::kNone}},
      {"DRIVER", {true, false, Braces::kNone}},    {"DRIVERS", {true, false, Braces::kNone}},
      {"ATTR", {true, true, Braces::kRequired}},   {"ATTRS", {true, false, Braces::kRequired}},
      {"SYSCTL", {true, true, Braces::kRequired}}, {"ENV", {true, true, Braces::kRequired}},
      {"CONST", {true, false, Braces::kRequired}}, {"TAG", {true, true, Braces::kNone}},
      {"TAGS", {true, false, Braces::kNone}},      {"TEST", {true, false, Braces::kOptional}},
      {"PROGRAM", {true, true, Braces::kNone}},    {"RESULT", {true, false, Braces::kNone}},
      {"OWNER", {false, true, Braces::kNone}},     {"GROUP", {false, true, Braces::kNone}},
      {"MODE", {false, true, Braces::kNone}},      {"SECLABEL", {false, true, Braces::kRequired}},
      {"RUN", {false, true, Braces::kOptional}},   {"LABEL", {false, true, Braces::kNone}},
      {"GOTO", {false, true, Braces::kNone}},      {"IMPORT", {true, true, Braces::kRequired}},
      {"OPTIONS", {false, true, Braces::kNone}},
  };
  return keys;
}

bool IsMatchOp(const std::string& op) { return op == "==" || op == "!="; }

// Parses one logical line into *rule; returns an error text or nothing.
std::optional<std::string> ParseRule(std::string_view text, Rule* rule) {
  std::size_t quotes = 0;
  for (std::size_t k = 0; k < text.size(); ++k) {
    if (text[k] == '\\') {
      ++k;  // an escaped character
    } else if (text[k] == '"') {
      ++quotes;
    }
  }
  if (quotes % 2 != 0) return "unbalanced quote (" + std::to_string(quotes) + " '\"')";
  std::size_t i = 0;
  auto skip_space = [&] {
    while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
  };
  while (true) {
    skip_space();
    if (i == text.size()) break;
    Assignment a;
    const std::size_t key_start = i;
    while (i < text.size() && ((text[i] >= 'A' && text[i] <= 'Z'))) ++i;
    a.key = std::string(text.substr(key_start, i - key_start));
    if (a.key.empty()) return "expected a key at column " + std::to_string(i + 1);
    const auto spec = Keys().find(a.key);
    if (spec == Keys().end()) return "unknown key " + a.key;
    if (i < text.size() && text[i] == '{') {
      const std::size_t close = text.find('}', i);
      if (close == std::string_view::npos) return a.key + ": unbalanced '{'";
      a.attribute = std::string(text.substr(i + 1, close - i - 1));
      if (a.attribute.empty()) return a.key + ": empty {}";
      i = close + 1;
    }
    if (spec->second.braces == Braces::kRequired && a.attribute.empty()) {
      return a.key + " needs {...}";
    }
    if (spec->second.braces == Braces::kNone && !a.attribute.empty()) {
      return a.key + " takes no {...}";
    }
    skip_space();
    for (const char* op : {"==", "!=", "+=", "-=", ":=", "="}) {
      if (text.substr(i).starts_with(op)) {
        a.op = op;
        break;
      }
    }
    if (a.op.empty()) return a.key + ": expected an operator (== != = += -= :=)";
    i += a.op.size();
    const bool match = IsMatchOp(a.op);
    if (match && !spec->second.match) return a.key + " cannot be matched (" + a.op + ")";
    if (!match && !spec->second.assign) return a.key + " cannot be assigned (" + a.op + ")";
    if ((a.key == "LABEL" || a.key == "GOTO") && a.op != "=") return a.key + " takes only =";
    // IMPORT and PROGRAM run something and match its success: "=" means "==" for them.
    if ((a.key == "IMPORT" || a.key == "PROGRAM") && !match && a.op != "=") {
      return a.key + " takes == != or =";
    }
    skip_space();
    if (i == text.size() || text[i] != '"') return a.key + ": value must be in double quotes";
    ++i;
    bool closed = false;
    while (i < text.size()) {
      if (text[i] == '\\' && i + 1 < text.size()) {
        a.value += text[i + 1];
        i += 2;
        continue;
      }
      if (text[i] == '"') {
        closed = true;
        ++i;
        break;
      }
      a.value += text[i++];
    }
    if (!closed) return a.key + ": unbalanced quote";
    rule->parts.push_back(a);
    skip_space();
    if (i == text.size()) break;
    if (text[i] != ',')
      return "expected ',' after " + a.key + " at column " + std::to_string(i + 1);
    ++i;
  }
  if (rule->parts.empty()) return "empty rule";
  return std::nullopt;
}

const Assignment* Find(const Rule& rule, std::string_view key, std::string_view attribute,
                       std::string_view op) {
  for (const Assignment& a : rule.parts) {
    if (a.key == key && a.attribute == attribute && a.op == op) return &a;
  }
  return nullptr;
}

// Every problem found in the rules text, one line each ("line N: ..."); empty when fine.
std::vector<std::string> CheckRules(const std::string& text) {
  std::vector<std::string> errors;
  std::vector<Rule> rules;
  std::istringstream in(text);
  std::string line;
  std::string logical;
  int line_number = 0;
  int first_line = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (logical.empty()) first_line = line_number;
    const std::size_t start = line.find_first_not_of(" \t");
    if (logical.empty() && (start == std::string::npos || line[start] == '#')) continue;
    if (!line.empty() && line.back() == '\\') {  // continued on the next line
      logical += line.substr(0, line.size() - 1);
      continue;
    }
    logical += line;
    Rule rule;
    rule.line = first_line;
    if (const std::optional<std::string> error = ParseRule(logical, &rule)) {
      errors.push_back("line " + std::to_string(first_line) + ": " + *error);
    } else {
      rules.push_back(rule);
    }
    logical.clear();
  }
  if (!logical.empty()) errors.push_back("line " + std::to_string(first_line) + ": ends in '\\'");

  std::set<std::string> labels;
  for (const Rule& rule : rules) {
    if (const Assignment* label = Find(rule, "LABEL", "", "=")) {
      if (!labels.insert(label->value).second) {
        errors.push_back("line " + std::to_string(rule.line) + ": LABEL " + label->value +
                         " twice");
      }
    }
  }
  for (const Rule& rule : rules) {
    for (const Assignment& a : rule.parts) {
      if (a.key == "GOTO" && !labels.contains(a.value)) {
        errors.push_back("line " + std::to_string(rule.line) + ": GOTO " + a.value +
                         " has no LABEL");
      }
      if (a.key == "IMPORT" && a.attribute != "program" && a.attribute != "builtin" &&
          a.attribute != "file" && a.attribute != "db" && a.attribute != "cmdline" &&
          a.attribute != "parent") {
        errors.push_back("line " + std::to_string(rule.line) + ": unknown IMPORT{" + a.attribute +
                         "}");
      }
    }
  }

  std::map<std::string, std::string> port_of;  // symlink -> its port match
  for (const char* name : {"limo-lidar", "limo-base"}) {
    std::vector<const Rule*> naming;
    for (const Rule& rule : rules) {
      for (const Assignment& a : rule.parts) {
        if (a.key == "SYMLINK" && !IsMatchOp(a.op) && a.value == name) naming.push_back(&rule);
      }
    }
    if (naming.size() != 1) {
      errors.push_back(std::string(name) + ": named by " + std::to_string(naming.size()) +
                       " rules (expected 1)");
      continue;
    }
    const Rule& rule = *naming[0];
    const std::string where = "line " + std::to_string(rule.line) + ": " + name + ": ";
    const Assignment* port = Find(rule, "ENV", "ID_PATH", "==");
    if (port == nullptr) port = Find(rule, "KERNELS", "", "==");
    if (port == nullptr || port->value.empty()) {
      errors.push_back(where + "no USB port match (ENV{ID_PATH}==\"...\" or KERNELS==\"...\")");
    } else {
      port_of[name] = port->value;
    }
    const Assignment* group = Find(rule, "GROUP", "", "=");
    if (group == nullptr || group->value != "dialout") {
      errors.push_back(where + "GROUP=\"dialout\" missing");
    }
    const Assignment* mode = Find(rule, "MODE", "", "=");
    if (mode == nullptr || mode->value != "0660") errors.push_back(where + "MODE=\"0660\" missing");
  }
  if (port_of.size() == 2 && port_of["limo-lidar"] == port_of["limo-base"]) {
    errors.push_back("limo-lidar and limo-base match the same port " + port_of["limo-lidar"]);
  }
  return errors;
}

std::string ShippedRules() {
  std::ifstream in(std::string(LIMO_SOURCE_DIR) + "/packaging/60-limo-mapper.rules");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string Joined(const std::vector<std::string>& errors) {
  std::string out;
  for (const std::string& e : errors) out += e + "\n";
  return out;
}

// The shipped file with one piece replaced.
std::string Edited(const std::string& from, const std::string& to) {
  std::string text = ShippedRules();
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(UdevRulesTest, ShippedRulesPass) {
  const std::string text = ShippedRules();
  ASSERT_FALSE(text.empty()) << "packaging/60-limo-mapper.rules not found";
  EXPECT_EQ(Joined(CheckRules(text)), "");
}

TEST(UdevRulesTest, ShippedRulesMatchTheCp210xAndTagForSystemd) {
  const std::string text = ShippedRules();
  EXPECT_NE(text.find("ENV{ID_VENDOR_ID}!=\"10c4\""), std::string::npos);
  EXPECT_NE(text.find("ENV{ID_MODEL_ID}!=\"ea60\""), std::string::npos);
  // Each naming rule carries TAG+="systemd" so that the .device units exist.
  std::istringstream in(text);
  std::string line;
  int tagged = 0;
  while (std::getline(in, line)) {
    if (line.find("SYMLINK+=") != std::string::npos && line[0] != '#') {
      EXPECT_NE(line.find("TAG+=\"systemd\""), std::string::npos) << line;
      ++tagged;
    }
  }
  EXPECT_EQ(tagged, 2);
}

TEST(UdevRulesTest, RejectsUnbalancedQuotes) {
  const std::vector<std::string> errors =
      CheckRules(Edited("SYMLINK+=\"limo-lidar\"", "SYMLINK+=\"limo-lidar"));
  EXPECT_NE(Joined(errors).find("unbalanced quote"), std::string::npos) << Joined(errors);
}

TEST(UdevRulesTest, RejectsUnknownKeysAndWrongOperators) {
  EXPECT_NE(Joined(CheckRules(Edited("GROUP=\"dialout\"", "GRUOP=\"dialout\"")))
                .find("unknown key GRUOP"),
            std::string::npos);
  EXPECT_NE(
      Joined(CheckRules(Edited("MODE=\"0660\"", "MODE==\"0660\""))).find("MODE cannot be matched"),
      std::string::npos);
  EXPECT_NE(Joined(CheckRules(Edited("KERNEL!=\"ttyUSB[0-9]*\"", "KERNEL=\"ttyUSB[0-9]*\"")))
                .find("KERNEL cannot be assigned"),
            std::string::npos);
  EXPECT_NE(Joined(CheckRules(Edited("ENV{ID_MODEL_ID}", "ENV"))).find("ENV needs {...}"),
            std::string::npos);
  EXPECT_NE(Joined(CheckRules(Edited("IMPORT{builtin}=\"usb_id\"", "IMPORT{builtin}+=\"usb_id\"")))
                .find("IMPORT takes == != or ="),
            std::string::npos);
  EXPECT_NE(Joined(CheckRules(Edited("IMPORT{builtin}", "IMPORT{bultin}"))).find("IMPORT{bultin}"),
            std::string::npos);
  EXPECT_NE(Joined(CheckRules(Edited(", SYMLINK+=\"limo-base\"", " SYMLINK+=\"limo-base\"")))
                .find("expected ','"),
            std::string::npos);
}

TEST(UdevRulesTest, RejectsAGotoWithoutLabel) {
  const std::vector<std::string> errors =
      CheckRules(Edited("LABEL=\"limo_mapper_end\"", "LABEL=\"limo_mapper_done\""));
  EXPECT_NE(Joined(errors).find("GOTO limo_mapper_end has no LABEL"), std::string::npos)
      << Joined(errors);
}

TEST(UdevRulesTest, EachSymlinkNeedsItsOwnPortMatch) {
  // A name given without a port: both adapters would get it.
  std::vector<std::string> errors =
      CheckRules(Edited("ENV{ID_PATH}==\"pci-0000:00:14.0-usb-0:1:1.0\", ", ""));
  EXPECT_NE(Joined(errors).find("limo-lidar: no USB port match"), std::string::npos)
      << Joined(errors);
  // Both names on one port.
  errors = CheckRules(Edited("usb-0:2:1.0", "usb-0:1:1.0"));
  EXPECT_NE(Joined(errors).find("match the same port"), std::string::npos) << Joined(errors);
  // A missing name.
  errors = CheckRules(Edited("SYMLINK+=\"limo-base\"", "SYMLINK+=\"limo-chassis\""));
  EXPECT_NE(Joined(errors).find("limo-base: named by 0 rules"), std::string::npos)
      << Joined(errors);
  // KERNELS== is a port match too.
  errors =
      CheckRules(Edited("ENV{ID_PATH}==\"pci-0000:00:14.0-usb-0:2:1.0\"", "KERNELS==\"1-2:1.0\""));
  EXPECT_EQ(Joined(errors), "");
}

TEST(UdevRulesTest, RejectsAWrongGroupOrMode) {
  std::vector<std::string> errors = CheckRules(Edited("SYMLINK+=\"limo-lidar\", GROUP=\"dialout\"",
                                                      "SYMLINK+=\"limo-lidar\", GROUP=\"users\""));
  EXPECT_NE(Joined(errors).find("limo-lidar: GROUP=\"dialout\" missing"), std::string::npos)
      << Joined(errors);
  errors = CheckRules(Edited("SYMLINK+=\"limo-base\", GROUP=\"dialout\", MODE=\"0660\"",
                             "SYMLINK+=\"limo-base\", GROUP=\"dialout\", MODE=\"0666\""));
  EXPECT_NE(Joined(errors).find("limo-base: MODE=\"0660\" missing"), std::string::npos)
      << Joined(errors);
}

TEST(UdevRulesTest, ContinuationLinesAndEscapedQuotes) {
  EXPECT_EQ(
      Joined(CheckRules("ENV{A}==\"x\\\"y\", \\\n  GOTO=\"end\"\nLABEL=\"end\"\n")).find("line"),
      std::string::npos);
  EXPECT_NE(Joined(CheckRules("ENV{A}==\"x\", \\\n")).find("ends in '\\'"), std::string::npos);
}

}  // namespace
