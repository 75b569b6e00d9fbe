#ifndef LIMO_APP_MAP_ARCHIVE_H_
#define LIMO_APP_MAP_ARCHIVE_H_

// The daemon's map generations (docs/reliability.md "No map lost"). The current map lives in
// the output folder (map.yaml, the image it names, map.png, trajectory.txt, truth.txt); a
// finished one is moved, whole, into maps/<UTC yyyymmdd-hhmmss>[-N]/ beside it, where N
// tells apart generations saved in the same second. The daemon archives the previous run's
// map before it starts mapping, and `new-map` archives the current one.
//
// Archiving never loses a file: every file is hard-linked (copied where links fail) into a
// temporary folder maps/.archive.tmp.XXXXXX, which is flushed and renamed into place without
// replacing anything (renameat2 RENAME_NOREPLACE); only then are the originals unlinked. A
// crash before the rename leaves the originals (the temporary folder is removed next time);
// a crash after it leaves the originals beside an archive holding the same files (the same
// inodes), which the next call recognises and does not archive twice. Retention: at most
// `keep` archives stay; the oldest go first, never the one just made.
//
// Errors: false with *error naming the path and the errno text; nothing is unlinked then.
// Threads: one caller at a time per folder. Allocates: freely (file-handling time only).

#include <string>
#include <string_view>

namespace app {

// The files of a map generation, in the output folder.
inline constexpr std::string_view kMapGenerationFiles[] = {
    "map.yaml", "map.pgm", "map-b.pgm", "map.png", "trajectory.txt", "truth.txt"};

struct MapArchiveResult {
  std::string folder;             // the archive now holding the map; empty when there was nothing
  int files = 0;                  // files moved
  int pruned = 0;                 // old archives removed by the retention limit
  bool already_archived = false;  // the files were in an archive already (an interrupted run)
};

// Moves the map generation files found in `dir` (regular files only; symlinks and folders
// of those names are left alone) into a new archive under dir/maps/, then keeps the `keep`
// newest archives (keep >= 1).
[[nodiscard]] bool ArchiveMapGeneration(const std::string& dir, int keep, MapArchiveResult* result,
                                        std::string* error);

// True for the names of archive folders: yyyymmdd-hhmmss, optionally -N (N from 1 to 9999).
[[nodiscard]] bool IsArchiveFolderName(std::string_view name);

}  // namespace app

#endif  // LIMO_APP_MAP_ARCHIVE_H_
