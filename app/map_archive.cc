#include "app/map_archive.h"

#include <dirent.h>
#include <fcntl.h>
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <utility>
#include <vector>

#include "app/atomic_file.h"

namespace app {
namespace {

namespace fs = std::filesystem;

constexpr char kArchiveTempPrefix[] = ".archive.tmp.";
constexpr int kMaxSameSecond = 9999;

bool IsDigits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// (stamp, N) of an archive folder name, for ordering.
std::pair<std::string, int> ArchiveKey(const std::string& name) {
  if (name.size() == 15) return {name, 0};
  return {name.substr(0, 15), std::atoi(name.c_str() + 16)};
}

std::string UtcStamp(std::time_t when) {
  std::tm tm{};
  gmtime_r(&when, &tm);
  char text[32];
  std::strftime(text, sizeof(text), "%Y%m%d-%H%M%S", &tm);
  return text;
}

struct Present {
  std::string name;
  struct stat st;
};

// Hard link, or a copy where the file system refuses links.
bool LinkOrCopy(const std::string& from, const std::string& to, std::string* error) {
  if (link(from.c_str(), to.c_str()) == 0) return true;
  const int link_errno = errno;
  if (link_errno != EXDEV && link_errno != EPERM && link_errno != EMLINK) {
    *error = "cannot link " + from + " into " + to + ": " + std::strerror(link_errno);
    return false;
  }
  std::error_code ec;
  fs::copy_file(from, to, fs::copy_options::none, ec);
  if (ec) {
    *error = "cannot copy " + from + " to " + to + ": " + ec.message();
    return false;
  }
  return true;
}

// The archive under `maps` that already holds `file` (the same inode), or empty.
std::string ArchiveHolding(const std::string& maps, const Present& file) {
  DIR* folder = opendir(maps.c_str());
  if (folder == nullptr) return {};
  std::string found;
  while (const dirent* entry = readdir(folder)) {
    if (!IsArchiveFolderName(entry->d_name)) continue;
    struct stat st {};
    const std::string candidate = maps + "/" + entry->d_name + "/" + file.name;
    if (lstat(candidate.c_str(), &st) == 0 && st.st_dev == file.st.st_dev &&
        st.st_ino == file.st.st_ino) {
      found = maps + "/" + entry->d_name;
      break;
    }
  }
  closedir(folder);
  return found;
}

// Removes temporary archive folders left by a crash, and the oldest archives beyond `keep`
// (never `spare`). Returns how many archives it removed.
int Prune(const std::string& maps, int keep, const std::string& spare) {
  std::vector<std::string> archives;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(maps, ec)) {
    const std::string name = entry.path().filename().string();
    std::error_code type_ec;
    if (!entry.is_directory(type_ec) || entry.is_symlink(type_ec)) continue;
    if (name.rfind(kArchiveTempPrefix, 0) == 0 &&
        name.size() == sizeof(kArchiveTempPrefix) - 1 + 6) {
      fs::remove_all(entry.path(), ec);
    } else if (IsArchiveFolderName(name)) {
      archives.push_back(name);
    }
  }
  std::sort(archives.begin(), archives.end(), [](const std::string& a, const std::string& b) {
    return ArchiveKey(a) < ArchiveKey(b);
  });
  int removed = 0;
  for (std::size_t i = 0;
       i < archives.size() && archives.size() - i > static_cast<std::size_t>(keep); ++i) {
    const std::string path = maps + "/" + archives[i];
    if (path == spare) continue;
    fs::remove_all(path, ec);
    if (!ec) ++removed;
  }
  if (removed > 0) SyncFolder(maps);
  return removed;
}

}  // namespace

bool IsArchiveFolderName(std::string_view name) {
  if (name.size() < 15 || name[8] != '-' || !IsDigits(name.substr(0, 8)) ||
      !IsDigits(name.substr(9, 6))) {
    return false;
  }
  if (name.size() == 15) return true;
  const std::string_view n = name.substr(16);
  return name[15] == '-' && IsDigits(n) && n.size() <= 4 && n.front() != '0';
}

bool ArchiveMapGeneration(const std::string& dir, int keep, MapArchiveResult* result,
                          std::string* error) {
  *result = MapArchiveResult();
  if (keep < 1) {
    *error = "keep " + std::to_string(keep) + " archives: at least 1";
    return false;
  }
  std::vector<Present> present;
  std::time_t newest = 0;
  for (const std::string_view name : kMapGenerationFiles) {
    Present file{std::string(name), {}};
    if (lstat((dir + "/" + file.name).c_str(), &file.st) != 0 || !S_ISREG(file.st.st_mode)) {
      continue;
    }
    newest = std::max(newest, file.st.st_mtime);
    present.push_back(file);
  }
  const std::string maps = dir + "/maps";
  if (present.empty()) {
    result->pruned = fs::is_directory(maps) ? Prune(maps, keep, {}) : 0;
    return true;
  }
  if (mkdir(maps.c_str(), 0755) != 0 && errno != EEXIST) {
    *error = "cannot create " + maps + ": " + std::strerror(errno);
    return false;
  }
  const auto unlink_originals = [&] {
    for (const Present& file : present) unlink((dir + "/" + file.name).c_str());
    SyncFolder(dir);
  };
  // An earlier call that stopped between the rename and the unlinks.
  const std::string holder = ArchiveHolding(maps, present.front());
  if (!holder.empty()) {
    bool all = true;
    for (const Present& file : present) {
      struct stat st {};
      all = all && lstat((holder + "/" + file.name).c_str(), &st) == 0 &&
            st.st_ino == file.st.st_ino && st.st_dev == file.st.st_dev;
    }
    if (all) {
      unlink_originals();
      result->folder = holder;
      result->files = static_cast<int>(present.size());
      result->already_archived = true;
      result->pruned = Prune(maps, keep, holder);
      return true;
    }
  }
  std::string temp = maps + "/" + kArchiveTempPrefix + "XXXXXX";
  if (mkdtemp(temp.data()) == nullptr) {
    *error = "cannot create a folder in " + maps + ": " + std::strerror(errno);
    return false;
  }
  (void)chmod(temp.c_str(), 0755);
  std::error_code ec;
  for (const Present& file : present) {
    if (!LinkOrCopy(dir + "/" + file.name, temp + "/" + file.name, error)) {
      fs::remove_all(temp, ec);
      return false;
    }
  }
  SyncFolder(temp);
  const std::string stamp = UtcStamp(newest);
  std::string folder;
  for (int n = 1; n <= kMaxSameSecond && folder.empty(); ++n) {
    std::string candidate = maps;  // (appends: GCC 12's -Wrestrict misfires on + chains)
    candidate += '/';
    candidate += stamp;
    if (n > 1) {
      candidate += '-';
      candidate += std::to_string(n);
    }
    if (renameat2(AT_FDCWD, temp.c_str(), AT_FDCWD, candidate.c_str(), RENAME_NOREPLACE) == 0) {
      folder = candidate;
    } else if (errno != EEXIST && errno != ENOTEMPTY) {
      *error = "cannot rename " + temp + " to " + candidate + ": " + std::strerror(errno);
      fs::remove_all(temp, ec);
      return false;
    }
  }
  if (folder.empty()) {
    *error =
        "more than " + std::to_string(kMaxSameSecond) + " archives named " + stamp + " in " + maps;
    fs::remove_all(temp, ec);
    return false;
  }
  SyncFolder(maps);
  unlink_originals();
  result->folder = folder;
  result->files = static_cast<int>(present.size());
  result->pruned = Prune(maps, keep, folder);
  return true;
}

}  // namespace app
