// libFuzzer target for the TOML config loaders (built only with LIMO_FUZZ=ON and clang):
// arbitrary bytes through app::ParseDaemonConfig (the daemon's schema, [trajectory_builder_2d]
// and [pose_graph] included) and app::ParseSlamOptions (the SLAM schema alone, as `replay
// --config` reads a file).
//
// Invariants checked: no crash or sanitizer report (toml++'s recursion included: the text
// passes app/toml_limits.h first); every failure has a message naming the source; a config
// that parses is formatted (FormatDaemonConfig) and that text parses again, or fails with a
// message.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "app/daemon_config.h"
#include "app/slam_config.h"

namespace {

constexpr std::string_view kSource = "fuzz.toml";

void RequireMessage(bool ok, const std::string& error, std::string_view source) {
  if (!ok && (error.empty() || error.find(source) == std::string::npos)) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);

  app::DaemonConfig config;
  std::string error;
  // A base folder that does not exist: relative worlds are missing, never read.
  const bool ok =
      app::ParseDaemonConfig(text, kSource, "/nonexistent-config-fuzz", &config, &error);
  RequireMessage(ok, error, kSource);
  if (ok) {
    if (config.source_text != text) std::abort();
    const std::string formatted = app::FormatDaemonConfig(config);
    app::DaemonConfig again;
    std::string again_error;
    const bool again_ok =
        app::ParseDaemonConfig(formatted, "formatted.toml", "", &again, &again_error);
    RequireMessage(again_ok, again_error, "formatted.toml");
  }

  app::SlamOptions slam;
  error.clear();
  RequireMessage(app::ParseSlamOptions(text, kSource, &slam, &error), error, kSource);
  error.clear();
  RequireMessage(app::ParseSlamOptions(text, kSource, &slam, &error, {}), error, kSource);
  return 0;
}
