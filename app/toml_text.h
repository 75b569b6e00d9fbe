#ifndef LIMO_APP_TOML_TEXT_H_
#define LIMO_APP_TOML_TEXT_H_

// Small helpers the TOML config loaders (app/slam_config.cc, app/daemon_config.cc) share for
// their messages. Threads: any. Allocates: never.

#include <algorithm>
#include <string_view>

#include <toml++/toml.h>

namespace app {

// A key TOML can write unquoted: letters, digits, '_' and '-'.
[[nodiscard]] inline bool IsBareTomlKey(std::string_view key) {
  if (key.empty()) return false;
  return std::all_of(key.begin(), key.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

// "a table", "an integer", ... for "expected X, got Y" messages.
[[nodiscard]] inline std::string_view TomlTypeName(toml::node_type type) {
  switch (type) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a float";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    case toml::node_type::none:
      break;
  }
  return "nothing";
}

}  // namespace app

#endif  // LIMO_APP_TOML_TEXT_H_
