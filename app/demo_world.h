#ifndef LIMO_APP_DEMO_WORLD_H_
#define LIMO_APP_DEMO_WORLD_H_

// The world `limo-mapper demo` drives through by default: config/worlds/apartment.world,
// compiled into the binary (app/CMakeLists.txt generates the definition at configure time),
// so the demo runs from any folder on any machine.
//
// Threads: any. Allocates: never.

#include <string_view>

namespace app {

// The name messages give the embedded world.
inline constexpr std::string_view kEmbeddedDemoWorldName = "apartment.world (built in)";

// The text of config/worlds/apartment.world as it was when the binary was built.
std::string_view EmbeddedDemoWorld();

// config/freiburg.toml as it was at build time: the options the demo replays Intel with
// (local and global SLAM).
inline constexpr std::string_view kEmbeddedFreiburgConfigName = "freiburg.toml (built in)";
std::string_view EmbeddedFreiburgConfig();

}  // namespace app

#endif  // LIMO_APP_DEMO_WORLD_H_
