// The `time x y theta` trajectory file (app/trajectory_file.h).

#include "app/trajectory_file.h"

#include "app/atomic_file.h"

#include <unistd.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>

namespace app {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f != nullptr) std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v'; }

std::string Quoted(std::string_view s) {
  constexpr std::size_t kMaxShown = 40;
  std::string out = "'";
  out.append(s.substr(0, kMaxShown));
  if (s.size() > kMaxShown) out += "...";
  out += "'";
  return out;
}

}  // namespace

bool ParseNumbers(std::string_view text, std::span<double> out, std::string* why) {
  std::size_t found = 0;
  std::size_t i = 0;
  while (true) {
    while (i < text.size() && IsBlank(text[i])) ++i;
    if (i == text.size()) break;
    std::size_t end = i;
    while (end < text.size() && !IsBlank(text[end])) ++end;
    const std::string_view word = text.substr(i, end - i);
    i = end;
    if (found < out.size()) {
      // from_chars takes no leading '+'; accept it as strtod would.
      const std::string_view digits = word.front() == '+' ? word.substr(1) : word;
      double v = 0.0;
      const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
      if (digits.empty() || ec != std::errc() || ptr != digits.data() + digits.size()) {
        *why = Quoted(word) + " is not a number";
        return false;
      }
      if (!std::isfinite(v)) {
        *why = Quoted(word) + " is not finite";
        return false;
      }
      out[found] = v;
    }
    ++found;
  }
  if (found != out.size()) {
    *why = "expected " + std::to_string(out.size()) + " numbers, found " + std::to_string(found);
    return false;
  }
  return true;
}

bool ForEachDataLine(
    const std::string& path,
    const std::function<bool(int line_number, std::string_view text, std::string* error)>& on_line,
    std::string* error) {
  File f(std::fopen(path.c_str(), "r"));
  if (!f) {
    *error = path + ": cannot open: " + std::strerror(errno);
    return false;
  }
  char* buffer = nullptr;
  std::size_t capacity = 0;
  int line_number = 0;
  bool ok = true;
  while (true) {
    errno = 0;
    const ssize_t n = ::getline(&buffer, &capacity, f.get());
    if (n < 0) break;
    ++line_number;
    std::string_view text(buffer, static_cast<std::size_t>(n));
    std::size_t first = 0;
    while (first < text.size() && IsBlank(text[first])) ++first;
    if (first == text.size() || text[first] == '#') continue;
    if (text.find('\0') != std::string_view::npos) {
      *error = path + ":" + std::to_string(line_number) + ": not a text line (NUL byte)";
      ok = false;
      break;
    }
    if (!on_line(line_number, text, error)) {
      ok = false;
      break;
    }
  }
  const bool read_error = std::ferror(f.get()) != 0;
  const int saved_errno = errno;
  std::free(buffer);
  if (ok && read_error) {
    *error = path + ": cannot read: " + std::strerror(saved_errno != 0 ? saved_errno : EIO);
    return false;
  }
  return ok;
}

bool ReadTrajectoryFile(const std::string& path, std::vector<TrajectoryEntry>* entries,
                        std::string* error) {
  entries->clear();
  return ForEachDataLine(
      path,
      [&](int line_number, std::string_view text, std::string* e) {
        std::array<double, 4> v{};
        std::string why;
        if (!ParseNumbers(text, v, &why)) {
          *e = path + ":" + std::to_string(line_number) + ": " + why +
               " (a trajectory line is 'time x y theta')";
          return false;
        }
        entries->push_back({v[0], v[1], v[2], v[3]});
        return true;
      },
      error);
}

bool WriteTrajectoryFile(const std::string& path, std::span<const TrajectoryEntry> entries,
                         std::string* error) {
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const TrajectoryEntry& e = entries[i];
    if (!std::isfinite(e.time_s) || !std::isfinite(e.x_m) || !std::isfinite(e.y_m) ||
        !std::isfinite(e.theta_rad)) {
      *error = path + ": entry " + std::to_string(i) + " has a non-finite value";
      return false;
    }
  }
  // A temporary name this program creates (never a fixed name a symlink could be planted at),
  // renamed into place.
  return WriteFileAtomically(
      path,
      [&entries](std::FILE* f) {
        if (std::fputs("# time x y theta (s, m, m, rad)\n", f) < 0) return false;
        for (const TrajectoryEntry& e : entries) {
          if (std::fprintf(f, "%.6f %.6f %.6f %.9f\n", e.time_s, e.x_m, e.y_m, e.theta_rad) < 0) {
            return false;
          }
        }
        return true;
      },
      error);
}

}  // namespace app
