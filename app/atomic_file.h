#ifndef LIMO_APP_ATOMIC_FILE_H_
#define LIMO_APP_ATOMIC_FILE_H_

// Files written only through names this program created (DESIGN.md "Contracts: Files").
//
// A file `dir/name` is written to a temporary file `dir/.name.tmp.XXXXXX` made by mkstemp(3)
// (O_CREAT | O_EXCL: never an existing file, never through a planted symlink), flushed to
// disk, then renamed over `dir/name` (rename(2) replaces a symlink at the target, it never
// follows it), and the folder entry is flushed. A reader sees the old file or the new one;
// a crash leaves at most a temporary file, which RemoveOwnTemporaries() recognises by its
// exact shape and removes at the next start. No other name is ever removed.
//
// Errors: false with *error naming the path and the errno text; no temporary file is left
// behind on a failure. Threads: any (no shared state). Allocates: freely (file-writing time,
// never in the SLAM loop).

#include <sys/stat.h>

#include <cstdio>
#include <functional>
#include <string>
#include <string_view>

namespace app {

// Writes a temporary file beside `path` (creating the folder), flushed to disk; *temp is its
// name. `write` gets the open file and returns false on a failure (errno set).
[[nodiscard]] bool WriteTemporaryFile(const std::string& path,
                                      const std::function<bool(std::FILE*)>& write,
                                      std::string* temp, std::string* error);

// Renames `temp` over `path` and flushes the folder entry; removes `temp` on failure.
[[nodiscard]] bool RenameIntoPlace(const std::string& temp, const std::string& path,
                                   std::string* error);

// WriteTemporaryFile() then RenameIntoPlace().
[[nodiscard]] bool WriteFileAtomically(const std::string& path,
                                       const std::function<bool(std::FILE*)>& write,
                                       std::string* error);

// The files this program writes into an output folder (maps, images, trajectories).
inline constexpr std::string_view kOwnOutputNames[] = {
    "map.pgm",   "map-b.pgm",        "map.yaml",
    "map.png",   "trajectory.txt",   "trajectory.png",
    "truth.txt", "ground_truth.txt", "scan_constraints.txt"};

// True for the names WriteTemporaryFile() makes for one of kOwnOutputNames: '.', the name,
// ".tmp.", then six characters of mkstemp's alphabet (letters and digits).
[[nodiscard]] bool IsOwnTemporaryName(std::string_view name);

// Removes the regular files of `dir` (not its subfolders, not symlinks) whose names
// IsOwnTemporaryName() accepts: the leftovers of a write that a crash interrupted. Returns how
// many it removed.
int RemoveOwnTemporaries(const std::string& dir);

// fsync(2) of a folder, so that a rename or unlink in it survives a power cut. Best effort.
void SyncFolder(const std::string& dir);

// "a directory", "a FIFO", "a character device", ... for the messages that refuse a file that
// is not a regular one (a config, a log, a world).
[[nodiscard]] inline const char* FileTypeName(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISLNK(mode)) return "a symbolic link";
  return "not a regular file";
}

}  // namespace app

#endif  // LIMO_APP_ATOMIC_FILE_H_
