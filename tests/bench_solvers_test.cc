// `limo-mapper bench solvers` end to end on a few cases: the JSON document has the structure
// that docs/benchmarks.md documents, all three solvers reach sane results (no failures, poses no
// worse than the initial guesses, the static LM at Ceres' cost), --plot writes a PNG, bad arguments
// are refused with a message naming them, and with Cartographer's dumps the Ceres backend agrees
// with every dumped result. Speeds are not asserted.

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <variant>

#include "core/internal/shared_data_test_support.h"

namespace {

struct Outcome {
  int exit_code = -1;
  std::string out;
};

Outcome RunLimoMapper(const std::string& arguments, bool with_stderr) {
  const std::string command =
      std::string(LIMO_MAPPER_BIN) + " " + arguments + (with_stderr ? " 2>&1" : " 2>/dev/null");
  Outcome o;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return o;
  char buffer[4096];
  std::size_t n = 0;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) o.out.append(buffer, n);
  const int status = pclose(pipe);
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return o;
}

// A minimal JSON reader: objects, strings, numbers and null (all the report uses).
struct Json {
  std::variant<std::nullptr_t, double, std::string, std::map<std::string, Json>> value;
  bool IsObject() const { return std::holds_alternative<std::map<std::string, Json>>(value); }
  bool IsNumber() const { return std::holds_alternative<double>(value); }
  const Json* Get(const std::string& key) const {
    if (!IsObject()) return nullptr;
    const auto& m = std::get<std::map<std::string, Json>>(value);
    const auto it = m.find(key);
    return it == m.end() ? nullptr : &it->second;
  }
  double Number(const std::string& key) const {
    const Json* j = Get(key);
    return j != nullptr && j->IsNumber() ? std::get<double>(j->value) : std::nan("");
  }
};

class JsonParser {
 public:
  explicit JsonParser(const std::string& text) : s_(text) {}
  bool Parse(Json* out) {
    if (!Value(out)) return false;
    Skip();
    return i_ == s_.size();
  }

 private:
  void Skip() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  bool String(std::string* out) {
    if (s_[i_] != '"') return false;
    for (++i_; i_ < s_.size(); ++i_) {
      if (s_[i_] == '"') {
        ++i_;
        return true;
      }
      if (s_[i_] == '\\') ++i_;
      if (i_ < s_.size()) *out += s_[i_];
    }
    return false;
  }
  bool Value(Json* out) {
    Skip();
    if (i_ >= s_.size()) return false;
    if (s_[i_] == '{') {
      std::map<std::string, Json> m;
      ++i_;
      Skip();
      if (i_ < s_.size() && s_[i_] == '}') {
        ++i_;
        out->value = m;
        return true;
      }
      for (;;) {
        Skip();
        std::string key;
        if (i_ >= s_.size() || !String(&key)) return false;
        Skip();
        if (i_ >= s_.size() || s_[i_++] != ':') return false;
        if (!Value(&m[key])) return false;
        Skip();
        if (i_ >= s_.size()) return false;
        if (s_[i_] == ',') {
          ++i_;
          continue;
        }
        if (s_[i_++] != '}') return false;
        out->value = std::move(m);
        return true;
      }
    }
    if (s_[i_] == '"') {
      std::string str;
      if (!String(&str)) return false;
      out->value = str;
      return true;
    }
    if (s_.compare(i_, 4, "null") == 0) {
      i_ += 4;
      out->value = nullptr;
      return true;
    }
    char* end = nullptr;
    const double d = std::strtod(s_.c_str() + i_, &end);
    if (end == s_.c_str() + i_) return false;
    i_ = static_cast<std::size_t>(end - s_.c_str());
    out->value = d;
    return true;
  }

  const std::string& s_;
  std::size_t i_ = 0;
};

constexpr const char* kSolvers[] = {"ceres", "tiny_solver", "static_lm"};
constexpr const char* kFields[] = {"mean_us", "median_us", "p99_us",   "mean_iterations",
                                   "rmse_m",  "rmse_rad",  "failures", "mean_final_cost"};

void ExpectSaneWorkload(const Json& doc, const std::string& name, int cases) {
  SCOPED_TRACE(name);
  const Json* w = doc.Get("workloads") ? doc.Get("workloads")->Get(name) : nullptr;
  ASSERT_NE(w, nullptr);
  EXPECT_EQ(w->Number("cases"), cases);
  const double initial_rmse = w->Number("initial_rmse_m");
  EXPECT_GT(initial_rmse, 0.0);
  for (const char* solver : kSolvers) {
    SCOPED_TRACE(solver);
    const Json* s = w->Get(solver);
    ASSERT_NE(s, nullptr);
    for (const char* field : kFields) EXPECT_TRUE(std::isfinite(s->Number(field))) << field;
    EXPECT_EQ(s->Number("failures"), 0);
    EXPECT_GT(s->Number("mean_us"), 0.0);
    EXPECT_LE(s->Number("median_us"), s->Number("p99_us"));
    EXPECT_GE(s->Number("mean_iterations"), 1.0);
    EXPECT_LE(s->Number("mean_iterations"), 21.0);
    EXPECT_GT(s->Number("mean_final_cost"), 0.0);
    // The matcher is pulled towards the initial translation, so it improves on it only a
    // little; it must not make the poses worse.
    EXPECT_LE(s->Number("rmse_m"), initial_rmse * 1.05);
  }
  const double ceres_cost = w->Get("ceres")->Number("mean_final_cost");
  EXPECT_NEAR(w->Get("static_lm")->Number("mean_final_cost"), ceres_cost, 1e-9 * ceres_cost);
  EXPECT_NEAR(w->Get("tiny_solver")->Number("mean_final_cost"), ceres_cost, 1e-3 * ceres_cost);
}

TEST(BenchSolversTest, JsonReportOfBothSyntheticWorkloads) {
  const std::string plot = std::string(LIMO_TEST_TMP_DIR) + "/bench_solvers_test.png";
  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  std::filesystem::remove(plot);
  const Outcome o = RunLimoMapper(
      "bench solvers --json --paper-runs 6 --paper-repetitions 2 --realistic-cases 8 "
      "--realistic-repetitions 1 --plot " +
          plot,
      false);
  ASSERT_EQ(o.exit_code, 0) << o.out;
  Json doc;
  ASSERT_TRUE(JsonParser(o.out).Parse(&doc)) << o.out;
  ASSERT_NE(doc.Get("cpu"), nullptr);
  EXPECT_TRUE(std::holds_alternative<std::string>(doc.Get("cpu")->value));
  ExpectSaneWorkload(doc, "paper", 6);
  ExpectSaneWorkload(doc, "realistic", 8);
  EXPECT_EQ(doc.Get("workloads")->Get("paper")->Number("mean_points"), 5.0);
  EXPECT_GT(doc.Get("workloads")->Get("realistic")->Number("mean_points"), 300.0);
  // No agreement counts without --workload-dir.
  EXPECT_EQ(doc.Get("workloads")->Get("paper")->Get("ceres")->Get("agree_cartographer_1e9"),
            nullptr);

  std::ifstream png(plot, std::ios::binary);
  ASSERT_TRUE(png.good()) << plot;
  std::string header(24, '\0');
  png.read(header.data(), 24);
  EXPECT_EQ(header.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(header.substr(12, 4), "IHDR");
  EXPECT_EQ(static_cast<unsigned char>(header[18]) * 256 + static_cast<unsigned char>(header[19]),
            800);  // width
}

TEST(BenchSolversTest, CartographerDumpsAgreeWithTheCeresBackend) {
  const std::string dir = std::string(LIMO_SHARED_DATA_DIR) + "/cartographer-scan-matcher";
  // The dumped workloads live in ../shared/data beside the checkout, not in the repository;
  // without them there is nothing to compare against, so the test says so and skips
  // (or fails, where LIMO_REQUIRE_SHARED_DATA is set, as in CI).
  if (!std::filesystem::exists(dir + "/workload_a_cases.txt.bz2")) {
    LIMO_SKIP_WITHOUT_SHARED_DATA("Cartographer workloads not found in " << dir);
  }
  const Outcome o = RunLimoMapper(
      "bench solvers --json --paper-repetitions 1 --realistic-repetitions 1 "
      "--workload-dir " +
          dir,
      false);
  ASSERT_EQ(o.exit_code, 0) << o.out;
  Json doc;
  ASSERT_TRUE(JsonParser(o.out).Parse(&doc)) << o.out;
  ExpectSaneWorkload(doc, "paper", 20);
  ExpectSaneWorkload(doc, "realistic", 1000);
  for (const char* name : {"paper", "realistic"}) {
    const Json& w = *doc.Get("workloads")->Get(name);
    const double cases = w.Number("cases");
    EXPECT_EQ(w.Get("ceres")->Number("agree_cartographer_1e9"), cases) << name;
    EXPECT_EQ(w.Get("ceres")->Number("agree_cartographer_iterations"), cases) << name;
    EXPECT_TRUE(std::isfinite(w.Get("static_lm")->Number("agree_cartographer_1e6"))) << name;
    EXPECT_TRUE(std::isfinite(w.Get("tiny_solver")->Number("agree_cartographer_1e6"))) << name;
  }
}

TEST(BenchSolversTest, RefusesBadArgumentsNamingThem) {
  Outcome o = RunLimoMapper("bench solvers --workload-dir /nonexistent/limo", true);
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.out.find("/nonexistent/limo"), std::string::npos) << o.out;
  o = RunLimoMapper("bench solvers --paper-runs 0", true);
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.out.find("--paper-runs"), std::string::npos) << o.out;
  o = RunLimoMapper(
      "bench solvers --paper-runs 2 --paper-repetitions 1 --realistic-cases 1 "
      "--realistic-repetitions 1 --plot /nonexistent/limo/plot.png",
      true);
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_NE(o.out.find("/nonexistent/limo/plot.png"), std::string::npos) << o.out;
  // A folder without the dump files.
  o = RunLimoMapper("bench solvers --workload-dir " + std::string(LIMO_TEST_TMP_DIR), true);
  EXPECT_EQ(o.exit_code, 1);
  EXPECT_NE(o.out.find("workload_a_grid.txt.bz2"), std::string::npos) << o.out;
}

}  // namespace
