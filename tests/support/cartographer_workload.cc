#include "tests/support/cartographer_workload.h"

#include <bzlib.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace tests {
namespace {

// A cursor over the decompressed text that reads one line at a time.
class LineReader {
 public:
  explicit LineReader(const std::string& text) : text_(text) {}

  // Next line that is neither empty nor a '#' comment; false at the end of the text.
  bool NextDataLine(const char** begin, const char** end) {
    while (pos_ < text_.size()) {
      const std::size_t eol = text_.find('\n', pos_);
      const std::size_t stop = eol == std::string::npos ? text_.size() : eol;
      const char* b = text_.data() + pos_;
      const char* e = text_.data() + stop;
      pos_ = stop + 1;
      ++line_;
      while (b < e && (*b == ' ' || *b == '\t' || *b == '\r')) ++b;
      if (b == e || *b == '#') continue;
      *begin = b;
      *end = e;
      return true;
    }
    return false;
  }
  int line() const { return line_; }

 private:
  const std::string& text_;
  std::size_t pos_ = 0;
  int line_ = 0;
};

// Parses whitespace-separated numbers from [*p, end); strtod/strtof stop at the first
// non-number, so each line must hold exactly what the caller asks for.
bool ParseDouble(const char** p, const char* end, double* value) {
  while (*p < end && (**p == ' ' || **p == '\t')) ++*p;
  if (*p >= end) return false;
  char* stop = nullptr;
  errno = 0;
  *value = std::strtod(*p, &stop);
  if (stop == *p || errno == ERANGE || stop > end) return false;
  *p = stop;
  return true;
}

bool ParseFloat(const char** p, const char* end, float* value) {
  while (*p < end && (**p == ' ' || **p == '\t')) ++*p;
  if (*p >= end) return false;
  char* stop = nullptr;
  errno = 0;
  *value = std::strtof(*p, &stop);
  if (stop == *p || errno == ERANGE || stop > end) return false;
  *p = stop;
  return true;
}

bool ParseInt(const char** p, const char* end, int* value) {
  double v = 0.0;
  if (!ParseDouble(p, end, &v)) return false;
  *value = static_cast<int>(v);
  return static_cast<double>(*value) == v;
}

bool AtEnd(const char* p, const char* end) {
  while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
  return p == end;
}

bool Keyword(const char** p, const char* end, const char* word) {
  const std::size_t n = std::strlen(word);
  if (static_cast<std::size_t>(end - *p) < n || std::strncmp(*p, word, n) != 0) return false;
  *p += n;
  return *p == end || **p == ' ' || **p == '\t';
}

void SetError(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
}

std::string At(const std::string& path, int line) { return path + ":" + std::to_string(line); }

bool ParseGrid(const std::string& path, const std::string& text, CartographerGrid* grid,
               std::string* error) {
  LineReader reader(text);
  const char* b = nullptr;
  const char* e = nullptr;
  if (!reader.NextDataLine(&b, &e) || !ParseDouble(&b, e, &grid->resolution) ||
      !ParseDouble(&b, e, &grid->max_x) || !ParseDouble(&b, e, &grid->max_y) ||
      !ParseInt(&b, e, &grid->num_x_cells) || !ParseInt(&b, e, &grid->num_y_cells) ||
      !AtEnd(b, e)) {
    SetError(error, At(path, reader.line()) +
                        ": expected 'resolution max_x max_y num_x_cells num_y_cells'");
    return false;
  }
  if (!(grid->resolution > 0.0) || grid->num_x_cells <= 0 || grid->num_y_cells <= 0 ||
      grid->num_x_cells > 100000 || grid->num_y_cells > 100000) {
    SetError(error, At(path, reader.line()) + ": bad grid size or resolution");
    return false;
  }
  grid->correspondence_cost.assign(
      static_cast<std::size_t>(grid->num_x_cells) * static_cast<std::size_t>(grid->num_y_cells),
      0.0f);
  float* out = grid->correspondence_cost.data();
  for (int j = 0; j < grid->num_y_cells; ++j) {
    if (!reader.NextDataLine(&b, &e)) {
      SetError(error, path + ": only " + std::to_string(j) + " of " +
                          std::to_string(grid->num_y_cells) + " grid rows");
      return false;
    }
    for (int i = 0; i < grid->num_x_cells; ++i) {
      if (!ParseFloat(&b, e, out)) {
        SetError(error, At(path, reader.line()) + ": expected " +
                            std::to_string(grid->num_x_cells) + " values, got " +
                            std::to_string(i));
        return false;
      }
      ++out;
    }
    if (!AtEnd(b, e)) {
      SetError(error, At(path, reader.line()) + ": more than " + std::to_string(grid->num_x_cells) +
                          " values");
      return false;
    }
  }
  if (reader.NextDataLine(&b, &e)) {
    SetError(error, At(path, reader.line()) + ": text after the last grid row");
    return false;
  }
  return true;
}

bool ParsePose(const char** p, const char* end, solvers::Pose2D* pose) {
  return ParseDouble(p, end, &pose->x) && ParseDouble(p, end, &pose->y) &&
         ParseDouble(p, end, &pose->theta);
}

bool ParseCases(const std::string& path, const std::string& text,
                std::vector<CartographerCase>* cases, std::string* error) {
  LineReader reader(text);
  const char* b = nullptr;
  const char* e = nullptr;
  while (reader.NextDataLine(&b, &e)) {
    CartographerCase c;
    int n = 0;
    if (!Keyword(&b, e, "case") || !ParseInt(&b, e, &c.id) || !ParseInt(&b, e, &n) ||
        !AtEnd(b, e) || n <= 0 || n > 1000000) {
      SetError(error, At(path, reader.line()) + ": expected 'case <id> <n_points>'");
      return false;
    }
    if (!reader.NextDataLine(&b, &e) || !Keyword(&b, e, "truth") || !ParsePose(&b, e, &c.truth) ||
        !AtEnd(b, e)) {
      SetError(error, At(path, reader.line()) + ": expected 'truth x y theta'");
      return false;
    }
    if (!reader.NextDataLine(&b, &e) || !Keyword(&b, e, "init") || !ParsePose(&b, e, &c.init) ||
        !AtEnd(b, e)) {
      SetError(error, At(path, reader.line()) + ": expected 'init x y theta'");
      return false;
    }
    c.points.resize(static_cast<std::size_t>(n));
    for (auto& point : c.points) {
      if (!reader.NextDataLine(&b, &e) || !ParseFloat(&b, e, &point.x()) ||
          !ParseFloat(&b, e, &point.y()) || !AtEnd(b, e)) {
        SetError(error, At(path, reader.line()) + ": expected a point 'px py' of case " +
                            std::to_string(c.id));
        return false;
      }
    }
    CartographerResult& r = c.result;
    if (!reader.NextDataLine(&b, &e) || !Keyword(&b, e, "result") || !ParsePose(&b, e, &r.pose) ||
        !ParseInt(&b, e, &r.iterations) || !ParseInt(&b, e, &r.successful) ||
        !ParseInt(&b, e, &r.unsuccessful) || !ParseDouble(&b, e, &r.initial_cost) ||
        !ParseDouble(&b, e, &r.final_cost) || !ParseInt(&b, e, &r.termination) || !AtEnd(b, e)) {
      SetError(error, At(path, reader.line()) +
                          ": expected 'result x y theta iterations successful unsuccessful "
                          "initial_cost final_cost termination'");
      return false;
    }
    cases->push_back(std::move(c));
  }
  if (cases->empty()) {
    SetError(error, path + ": no cases");
    return false;
  }
  return true;
}

}  // namespace

solvers::GridView2D CartographerGrid::View() const {
  solvers::GridView2D view;
  view.correspondence_cost = correspondence_cost.data();
  view.num_x_cells = num_x_cells;
  view.num_y_cells = num_y_cells;
  view.resolution = resolution;
  view.max_x = max_x;
  view.max_y = max_y;
  return view;
}

solvers::ScanMatchProblem CartographerWorkload::Problem(std::size_t index) const {
  const CartographerCase& c = cases[index];
  solvers::ScanMatchProblem problem;
  problem.points = std::span<const Eigen::Vector2f>(c.points.data(), c.points.size());
  problem.grid = grid.View();
  problem.target_translation = Eigen::Vector2d(c.init.x, c.init.y);
  problem.initial_pose = c.init;
  problem.weights = solvers::ScanMatchWeights{};
  return problem;
}

bool ReadBzip2File(const std::string& path, std::string* text, std::string* error) {
  FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) {
    SetError(error, path + ": cannot open (" + std::strerror(errno) + ")");
    return false;
  }
  int status = BZ_OK;
  BZFILE* bz = BZ2_bzReadOpen(&status, file, /*verbosity=*/0, /*small=*/0, nullptr, 0);
  if (status != BZ_OK) {
    BZ2_bzReadClose(&status, bz);
    std::fclose(file);
    SetError(error, path + ": not a bzip2 file");
    return false;
  }
  text->clear();
  char buffer[1 << 16];
  while (status == BZ_OK) {
    const int n = BZ2_bzRead(&status, bz, buffer, sizeof(buffer));
    if ((status == BZ_OK || status == BZ_STREAM_END) && n > 0) text->append(buffer, n);
  }
  const bool ok = status == BZ_STREAM_END;
  int close_status = BZ_OK;
  BZ2_bzReadClose(&close_status, bz);
  std::fclose(file);
  if (!ok) {
    SetError(error, path + ": bzip2 read failed (code " + std::to_string(status) + ")");
    return false;
  }
  return true;
}

std::optional<CartographerWorkload> LoadCartographerWorkload(const std::string& data_dir,
                                                             const std::string& name,
                                                             std::string* error) {
  const std::string base = data_dir + "/cartographer-scan-matcher/workload_" + name;
  const std::string grid_path = base + "_grid.txt.bz2";
  const std::string cases_path = base + "_cases.txt.bz2";
  CartographerWorkload workload;
  std::string text;
  if (!ReadBzip2File(grid_path, &text, error) ||
      !ParseGrid(grid_path, text, &workload.grid, error)) {
    return std::nullopt;
  }
  if (!ReadBzip2File(cases_path, &text, error) ||
      !ParseCases(cases_path, text, &workload.cases, error)) {
    return std::nullopt;
  }
  return workload;
}

}  // namespace tests
