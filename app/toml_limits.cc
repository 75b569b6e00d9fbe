#include "app/toml_limits.h"

#include <string>
#include <utility>

namespace app {
namespace {

// One pass over the text. A "chain" is a run of tokens joined by dots (a dotted key, a table
// header's name, or a number in a value): it starts at the first token after a structural
// character and ends at the next one ('=', ',', brackets, braces, '#', a newline). Counting
// every chain, values included, keeps the scan free of TOML's key/value grammar; no valid
// value has more than one dot outside a string.
class Scanner {
 public:
  Scanner(std::string_view text, std::string_view source, const TomlLimits& limits,
          std::string* error)
      : text_(text), source_(source), limits_(limits), error_(error) {}

  bool Run() {
    if (text_.size() > limits_.max_bytes) {
      *error_ = std::string(source_) + ": " + std::to_string(text_.size()) + " bytes, more than " +
                std::to_string(limits_.max_bytes) + " (a config is a few kilobytes)";
      return false;
    }
    while (i_ < text_.size() && !stopped_) Step();
    if (!stopped_) {
      EndChain();
      CheckLineLength();  // the last line, without a '\n'
    }
    return errors_ == 0;
  }

 private:
  void Step() {
    const char c = text_[i_];
    switch (c) {
      case '\n':
        EndChain();
        NewLine();
        return;
      case '#':
        EndChain();
        while (i_ < text_.size() && text_[i_] != '\n') ++i_;
        return;
      case ' ':
      case '\t':
      case '\r':
        ++i_;
        return;
      case '"':
      case '\'':
        StartToken();
        SkipString(c);
        return;
      case '.':
        StartToken();
        ++chain_parts_;
        ++i_;
        return;
      case '=':
      case ',':
        EndChain();
        ++i_;
        return;
      case '[':
        EndChain();
        if (depth_ == 0 && line_blank_) {  // a table header: [a.b] or [[a.b]]
          line_blank_ = false;
          in_header_ = true;
          ++i_;
          if (i_ < text_.size() && text_[i_] == '[') ++i_;
          return;
        }
        Open();
        return;
      case '{':
        EndChain();
        Open();
        return;
      case ']':
        EndChain();
        ++i_;
        if (in_header_) {
          in_header_ = false;
          if (i_ < text_.size() && text_[i_] == ']') ++i_;
        } else if (depth_ > 0) {
          --depth_;
        }
        return;
      case '}':
        EndChain();
        if (depth_ > 0) --depth_;
        ++i_;
        return;
      default:
        StartToken();
        ++i_;
        return;
    }
  }

  void StartToken() {
    line_blank_ = false;
    if (chain_parts_ == 0) {
      chain_parts_ = 1;
      chain_line_ = line_;
    }
  }

  void EndChain() {
    if (chain_parts_ > limits_.max_key_parts) {
      Fail(chain_line_, std::string(in_header_ ? "table header" : "key") + " has " +
                            std::to_string(chain_parts_) + " dotted parts, more than " +
                            std::to_string(limits_.max_key_parts));
      stopped_ = true;  // the structure is not followed further
    }
    chain_parts_ = 0;
  }

  void Open() {
    line_blank_ = false;
    ++depth_;
    ++i_;
    if (depth_ > limits_.max_nesting) {
      Fail(line_, "arrays and inline tables nested " + std::to_string(depth_) +
                      " deep, more than " + std::to_string(limits_.max_nesting));
      stopped_ = true;
    }
  }

  // At a '\n': checks the line that ends there and moves past it.
  void NewLine() {
    CheckLineLength();
    ++i_;
    ++line_;
    line_start_ = i_;
    line_blank_ = true;
  }

  void CheckLineLength() {
    const std::size_t length = i_ - line_start_;
    if (length > limits_.max_line_bytes) {
      Fail(line_, "line has " + std::to_string(length) + " bytes, more than " +
                      std::to_string(limits_.max_line_bytes));
    }
  }

  // From the opening quote `quote` to past the closing one (or to the end of the line for an
  // unterminated single-line string, which toml++ reports). Basic strings ('"') have escapes.
  void SkipString(char quote) {
    const bool basic = quote == '"';
    const bool multi_line =
        text_.substr(i_, 3) == std::string_view(quote == '"' ? "\"\"\"" : "'''");
    i_ += multi_line ? 3 : 1;
    while (i_ < text_.size() && !stopped_) {
      const char c = text_[i_];
      if (c == '\n') {
        if (!multi_line) return;
        NewLine();
      } else if (basic && c == '\\') {
        ++i_;  // the escaped character, unless it is a line break (counted as one)
        if (i_ < text_.size() && text_[i_] != '\n') ++i_;
      } else if (c == quote) {
        if (!multi_line) {
          ++i_;
          return;
        }
        if (i_ + 2 < text_.size() && text_[i_ + 1] == quote && text_[i_ + 2] == quote) {
          i_ += 3;
          // Up to two more quotes belong to the content ("""a""""" ends in two quotes).
          for (int k = 0; k < 2 && i_ < text_.size() && text_[i_] == quote; ++k) ++i_;
          return;
        }
        ++i_;
      } else {
        ++i_;
      }
    }
  }

  void Fail(int line, const std::string& what) {
    if (!error_->empty()) *error_ += "\n";
    *error_ += std::string(source_) + ":" + std::to_string(line) + ": " + what;
    if (++errors_ >= limits_.max_errors) stopped_ = true;
  }

  const std::string_view text_;
  const std::string_view source_;
  const TomlLimits& limits_;
  std::string* const error_;
  std::size_t i_ = 0;
  std::size_t line_start_ = 0;
  int line_ = 1;
  bool line_blank_ = true;  // only blanks so far on this line
  bool in_header_ = false;
  int depth_ = 0;
  int chain_parts_ = 0;
  int chain_line_ = 1;
  int errors_ = 0;
  bool stopped_ = false;
};

}  // namespace

bool CheckTomlLimits(std::string_view text, std::string_view source_name, std::string* error,
                     const TomlLimits& limits) {
  std::string message;
  if (Scanner(text, source_name, limits, &message).Run()) return true;
  *error = std::move(message);
  return false;
}

}  // namespace app
