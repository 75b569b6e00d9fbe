#ifndef LIMO_APP_TOML_LIMITS_H_
#define LIMO_APP_TOML_LIMITS_H_

// app::CheckTomlLimits: a bounded pre-check of TOML text, run on the raw bytes before toml++
// parses them. toml++ recurses once per dotted-key part, table-header part and nested array
// or inline table, so a key of 40000 parts overflows the stack; this scan refuses such text
// with a message instead. It is a single pass with no recursion and no allocation beyond the
// message, so any input is safe to give it.
//
// The scanner knows TOML's lexical structure: comments, basic and literal strings (single-
// and multi-line, with escapes in basic strings), quoted keys, table headers ([a.b] and
// [[a.b]]), key/value lines and the arrays and inline tables of values. Dots and brackets
// inside strings and comments do not count. Runs of dot-joined tokens are counted in values
// too (a number such as 1.5 is a run of two), which no valid value comes near the limit with. It
// does not validate TOML otherwise (toml++ does that afterwards): malformed text that stays within
// the limits passes.
//
// Errors read "<source>:<line>: <what>, more than <limit>" ("deep.toml:1: key has 40001
// dotted parts, more than 16"), one per line, in file order; the total size is checked first
// and alone ("<source>: 2000000 bytes, more than 1048576 ...").
//
// Threads: any; no shared state. Allocates: the message only.

#include <cstddef>
#include <string>
#include <string_view>

namespace app {

struct TomlLimits {
  std::size_t max_bytes = std::size_t{1} << 20;  // the whole text (kMaxConfigBytes)
  std::size_t max_line_bytes = 4096;             // one line, without its '\n'
  int max_key_parts = 16;                        // dotted parts of one key or table header
  int max_nesting = 16;                          // arrays and inline tables inside each other
  int max_errors = 8;                            // messages kept (the scan stops after them)
};

// True when `text` is within `limits`; otherwise false with every problem found in *error.
[[nodiscard]] bool CheckTomlLimits(std::string_view text, std::string_view source_name,
                                   std::string* error, const TomlLimits& limits = TomlLimits{});

}  // namespace app

#endif  // LIMO_APP_TOML_LIMITS_H_
