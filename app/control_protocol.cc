#include "app/control_protocol.h"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <system_error>

#include "core/check.h"

namespace app {
namespace {

constexpr std::size_t kMaxQuotedBytes = 40;  // bad values are quoted up to this length
constexpr int kMaxJsonDepth = 64;

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

// The length of the UTF-8 sequence that starts at s[i]; 0 when it is not one (a stray
// continuation byte, a truncated sequence, an overlong form, a surrogate, > U+10FFFF).
std::size_t Utf8SequenceLength(std::string_view s, std::size_t i) {
  const auto b0 = static_cast<unsigned char>(s[i]);
  if (b0 < 0x80) return 1;
  std::size_t n = 0;
  uint32_t cp = 0;
  uint32_t min = 0;
  if ((b0 & 0xE0) == 0xC0) {
    n = 2, cp = b0 & 0x1F, min = 0x80;
  } else if ((b0 & 0xF0) == 0xE0) {
    n = 3, cp = b0 & 0x0F, min = 0x800;
  } else if ((b0 & 0xF8) == 0xF0) {
    n = 4, cp = b0 & 0x07, min = 0x10000;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    const auto b = static_cast<unsigned char>(s[i + k]);
    if ((b & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (b & 0x3F);
  }
  if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

void AppendUtf8(uint32_t cp, std::string* out) {
  if (cp < 0x80) {
    *out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    *out += static_cast<char>(0xC0 | (cp >> 6));
    *out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    *out += static_cast<char>(0xE0 | (cp >> 12));
    *out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    *out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    *out += static_cast<char>(0xF0 | (cp >> 18));
    *out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    *out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    *out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

bool Fail(std::string* error, std::string text) {
  if (error != nullptr) *error = std::move(text);
  return false;
}

std::string ByteText(const char* what, unsigned char byte, std::size_t offset) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "%s (byte 0x%02X at offset %zu)", what, byte, offset);
  return buf;
}

// 'token' for an error message, cut at kMaxQuotedBytes.
std::string Quoted(std::string_view token) {
  std::string quoted = "'";
  quoted.append(token.substr(0, kMaxQuotedBytes));
  if (token.size() > kMaxQuotedBytes) quoted += "...";
  quoted += '\'';
  return quoted;
}

enum class NumberStatus : uint8_t { kOk, kNotANumber, kNotFinite };

NumberStatus ParseFiniteNumber(std::string_view token, double* value) {
  std::string_view digits = token;
  if (digits.size() > 1 && digits[0] == '+' && digits[1] != '-' && digits[1] != '+') {
    digits.remove_prefix(1);
  }
  const char* end = digits.data() + digits.size();
  const std::from_chars_result r = std::from_chars(digits.data(), end, *value);
  if (r.ptr != end) return NumberStatus::kNotANumber;
  if (r.ec == std::errc::result_out_of_range) return NumberStatus::kNotFinite;
  if (r.ec != std::errc()) return NumberStatus::kNotANumber;
  return std::isfinite(*value) ? NumberStatus::kOk : NumberStatus::kNotFinite;
}

// A forward-only reader of JSON text, enough to find top-level members and to check that a
// text is well formed.
class JsonScanner {
 public:
  explicit JsonScanner(std::string_view text) : s_(text) {}

  void SkipSpace() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r'))
      ++i_;
  }
  bool AtEnd() const { return i_ >= s_.size(); }
  bool Peek(char c) const { return i_ < s_.size() && s_[i_] == c; }
  bool Eat(char c) {
    if (!Peek(c)) return false;
    ++i_;
    return true;
  }
  std::size_t position() const { return i_; }

  // A string at the cursor; its unescaped bytes go to *out when out is not null.
  bool String(std::string* out) {
    if (!Eat('"')) return false;
    while (i_ < s_.size()) {
      const char c = s_[i_++];
      if (c == '"') return true;
      if (static_cast<unsigned char>(c) < 0x20) return false;
      if (c != '\\') {
        if (out != nullptr) *out += c;
        continue;
      }
      if (i_ >= s_.size()) return false;
      const char e = s_[i_++];
      char plain = 0;
      switch (e) {
        case '"':
        case '\\':
        case '/':
          plain = e;
          break;
        case 'b':
          plain = '\b';
          break;
        case 'f':
          plain = '\f';
          break;
        case 'n':
          plain = '\n';
          break;
        case 'r':
          plain = '\r';
          break;
        case 't':
          plain = '\t';
          break;
        case 'u': {
          uint32_t cp = 0;
          if (!Hex4(&cp)) return false;
          if (cp >= 0xD800 && cp <= 0xDBFF && i_ + 1 < s_.size() && s_[i_] == '\\' &&
              s_[i_ + 1] == 'u') {
            i_ += 2;
            uint32_t low = 0;
            if (!Hex4(&low) || low < 0xDC00 || low > 0xDFFF) return false;
            cp = 0x10000 + ((cp - 0xD800) << 10) + (low - 0xDC00);
          } else if (cp >= 0xD800 && cp <= 0xDFFF) {
            cp = 0xFFFD;
          }
          if (out != nullptr) AppendUtf8(cp, out);
          continue;
        }
        default:
          return false;
      }
      if (out != nullptr) *out += plain;
    }
    return false;
  }

  // Any value at the cursor, skipped.
  bool Value(int depth = 0) {
    if (depth > kMaxJsonDepth) return false;
    SkipSpace();
    if (Peek('"')) return String(nullptr);
    if (Eat('{')) {
      SkipSpace();
      if (Eat('}')) return true;
      while (true) {
        SkipSpace();
        if (!String(nullptr)) return false;
        SkipSpace();
        if (!Eat(':') || !Value(depth + 1)) return false;
        SkipSpace();
        if (Eat('}')) return true;
        if (!Eat(',')) return false;
      }
    }
    if (Eat('[')) {
      SkipSpace();
      if (Eat(']')) return true;
      while (true) {
        if (!Value(depth + 1)) return false;
        SkipSpace();
        if (Eat(']')) return true;
        if (!Eat(',')) return false;
      }
    }
    if (Literal("true") || Literal("false") || Literal("null")) return true;
    return Number();
  }

  bool Literal(std::string_view word) {
    if (s_.substr(i_, word.size()) != word) return false;
    i_ += word.size();
    return true;
  }

 private:
  bool Hex4(uint32_t* cp) {
    if (i_ + 4 > s_.size()) return false;
    const char* begin = s_.data() + i_;
    const std::from_chars_result r = std::from_chars(begin, begin + 4, *cp, 16);
    if (r.ec != std::errc() || r.ptr != begin + 4) return false;
    i_ += 4;
    return true;
  }
  bool Number() {
    const std::size_t start = i_;
    while (i_ < s_.size() && std::string_view("+-0123456789.eE").find(s_[i_]) != s_.npos) ++i_;
    if (i_ == start) return false;
    double v = 0.0;
    const char* begin = s_.data() + start;
    const std::from_chars_result r = std::from_chars(begin, s_.data() + i_, v);
    return r.ptr == s_.data() + i_;
  }

  std::string_view s_;
  std::size_t i_ = 0;
};

// Positions the scanner on the value of the top-level member `key`; false when absent or
// when the text is not an object.
bool FindMember(JsonScanner* scanner, std::string_view key) {
  scanner->SkipSpace();
  if (!scanner->Eat('{')) return false;
  scanner->SkipSpace();
  if (scanner->Peek('}')) return false;
  while (true) {
    scanner->SkipSpace();
    std::string name;
    if (!scanner->String(&name)) return false;
    scanner->SkipSpace();
    if (!scanner->Eat(':')) return false;
    scanner->SkipSpace();
    if (name == key) return true;
    if (!scanner->Value()) return false;
    scanner->SkipSpace();
    if (!scanner->Eat(',')) return false;
  }
}

}  // namespace

std::string_view ControlRequestName(ControlRequest::Kind kind) {
  switch (kind) {
    case ControlRequest::Kind::kStatus:
      return "status";
    case ControlRequest::Kind::kSaveMap:
      return "save-map";
    case ControlRequest::Kind::kNewMap:
      return "new-map";
    case ControlRequest::Kind::kVelocity:
      return "velocity";
    case ControlRequest::Kind::kStop:
      return "stop";
    case ControlRequest::Kind::kResume:
      return "resume";
  }
  return "?";
}

bool IsBlankControlLine(std::string_view line) {
  for (char c : line) {
    if (!IsBlank(c)) return false;
  }
  return true;
}

bool ParseControlRequest(std::string_view line, ControlRequest* request, std::string* error) {
  LIMO_CHECK(request != nullptr);
  if (line.size() > kMaxControlLineBytes) {
    return Fail(error, "request is longer than " + std::to_string(kMaxControlLineBytes) +
                           " bytes (" + std::to_string(line.size()) + ")");
  }
  for (std::size_t i = 0; i < line.size();) {
    const std::size_t n = Utf8SequenceLength(line, i);
    const auto byte = static_cast<unsigned char>(line[i]);
    if (n == 0) return Fail(error, ByteText("request is not UTF-8 text", byte, i));
    if (n == 1 && ((byte < 0x20 && !IsBlank(line[i])) || byte == 0x7F)) {
      return Fail(error, ByteText("request holds a control character", byte, i));
    }
    i += n;
  }
  // The words of the line; more than kMaxWords are only counted.
  constexpr std::size_t kMaxWords = 3;
  std::array<std::string_view, kMaxWords> words;
  std::size_t count = 0;
  for (std::size_t i = 0; i < line.size();) {
    while (i < line.size() && IsBlank(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !IsBlank(line[i])) ++i;
    if (i > start) {
      if (count < kMaxWords) words[count] = line.substr(start, i - start);
      ++count;
    }
  }
  if (count == 0) return Fail(error, "empty request");
  const std::string_view name = words[0];
  constexpr std::array kKinds = {ControlRequest::Kind::kStatus, ControlRequest::Kind::kSaveMap,
                                 ControlRequest::Kind::kNewMap, ControlRequest::Kind::kVelocity,
                                 ControlRequest::Kind::kStop,   ControlRequest::Kind::kResume};
  const ControlRequest::Kind* kind = nullptr;
  for (const ControlRequest::Kind& k : kKinds) {
    if (ControlRequestName(k) == name) kind = &k;
  }
  if (kind == nullptr) {
    return Fail(error, "unknown command " + Quoted(name) +
                           " (commands: status, save-map, new-map, velocity V W, stop, resume)");
  }
  const std::size_t arguments = count - 1;
  if (*kind != ControlRequest::Kind::kVelocity) {
    if (arguments != 0) {
      return Fail(error,
                  std::string(name) + " takes no arguments, got " + std::to_string(arguments));
    }
    *request = ControlRequest{};
    request->kind = *kind;
    return true;
  }
  if (arguments != 2) {
    return Fail(error,
                "velocity needs 2 numbers (V m/s, W rad/s), got " + std::to_string(arguments));
  }
  double values[2] = {0.0, 0.0};
  const char* const kNames[2] = {"V", "W"};
  for (int k = 0; k < 2; ++k) {
    const NumberStatus status = ParseFiniteNumber(words[1 + k], &values[k]);
    if (status == NumberStatus::kNotANumber) {
      return Fail(error, std::string("velocity ") + kNames[k] + " " + Quoted(words[1 + k]) +
                             " is not a number");
    }
    if (status == NumberStatus::kNotFinite) {
      return Fail(error, std::string("velocity ") + kNames[k] + " " + Quoted(words[1 + k]) +
                             " is not a finite number");
    }
  }
  *request = ControlRequest{};
  request->kind = ControlRequest::Kind::kVelocity;
  request->linear_mps = values[0];
  request->angular_radps = values[1];
  return true;
}

std::string JsonEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size() + 8);
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = Utf8SequenceLength(text, i);
    if (n == 0) {
      out += "\\ufffd";
      ++i;
      continue;
    }
    if (n > 1) {
      out.append(text.substr(i, n));
      i += n;
      continue;
    }
    const char c = text[i++];
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned char>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out;
}

std::string ControlErrorReply(std::string_view error) {
  return "{\"ok\":false,\"error\":\"" + JsonEscape(error) + "\"}";
}

std::optional<bool> FindJsonBool(std::string_view json, std::string_view key) {
  JsonScanner scanner(json);
  if (!FindMember(&scanner, key)) return std::nullopt;
  if (scanner.Literal("true")) return true;
  if (scanner.Literal("false")) return false;
  return std::nullopt;
}

std::optional<std::string> FindJsonString(std::string_view json, std::string_view key) {
  JsonScanner scanner(json);
  if (!FindMember(&scanner, key)) return std::nullopt;
  std::string value;
  if (!scanner.String(&value)) return std::nullopt;
  return value;
}

std::string PrettyJson(std::string_view json) {
  JsonScanner check(json);
  if (!check.Value()) return std::string(json);
  check.SkipSpace();
  if (!check.AtEnd()) return std::string(json);

  std::string out;
  int indent = 0;
  const auto newline = [&] {
    out += '\n';
    out.append(static_cast<std::size_t>(2 * indent), ' ');
  };
  for (std::size_t i = 0; i < json.size(); ++i) {
    const char c = json[i];
    if (c == '"') {  // copy the string, escapes included
      const std::size_t start = i++;
      while (i < json.size() && json[i] != '"') i += json[i] == '\\' ? 2 : 1;
      out.append(json.substr(start, i - start + 1));
      continue;
    }
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r') continue;
    if (c == '{' || c == '[') {
      std::size_t next = i + 1;
      while (next < json.size() &&
             (json[next] == ' ' || json[next] == '\t' || json[next] == '\n' || json[next] == '\r'))
        ++next;
      if (next < json.size() && (json[next] == '}' || json[next] == ']')) {
        out += c;
        out += json[next];
        i = next;
        continue;
      }
      out += c;
      ++indent;
      newline();
    } else if (c == '}' || c == ']') {
      --indent;
      newline();
      out += c;
    } else if (c == ',') {
      out += c;
      newline();
    } else if (c == ':') {
      out += ": ";
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace app
