#include "app/atomic_file.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace app {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kTempMarker = ".tmp.";
constexpr std::size_t kTempRandomChars = 6;

std::string FolderOf(const std::string& path) {
  const fs::path p(path);
  return p.has_parent_path() ? p.parent_path().string() : std::string(".");
}

bool IsAlnum(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
}

}  // namespace

void SyncFolder(const std::string& dir) {
  const int fd = open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  (void)fsync(fd);
  close(fd);
}

bool WriteTemporaryFile(const std::string& path, const std::function<bool(std::FILE*)>& write,
                        std::string* temp, std::string* error) {
  const std::string dir = FolderOf(path);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    *error = "cannot create directory " + dir + ": " +
             (ec ? ec.message() : std::string("not a directory"));
    return false;
  }
  std::string name(".");  // (appends: GCC 12 warns falsely on "." + string)
  name += fs::path(path).filename().string();
  name += kTempMarker;
  name.append(kTempRandomChars, 'X');
  *temp = (fs::path(dir) / name).string();
  // mkstemp: O_RDWR | O_CREAT | O_EXCL with a fresh random name, mode 0600.
  const int fd = mkostemp(temp->data(), O_CLOEXEC);
  if (fd < 0) {
    *error = "cannot write " + path + ": " + std::strerror(errno);
    return false;
  }
  (void)fchmod(fd, 0644);  // maps are for everyone to read
  std::FILE* file = fdopen(fd, "wb");
  if (file == nullptr) {
    *error = "cannot write " + path + ": " + std::strerror(errno);
    close(fd);
    unlink(temp->c_str());
    return false;
  }
  errno = 0;
  bool ok = write(file);
  int failure = ok ? 0 : (errno != 0 ? errno : EIO);
  if (ok && (std::fflush(file) != 0 || fsync(fileno(file)) != 0)) {
    ok = false;
    failure = errno;
  }
  if (std::fclose(file) != 0 && ok) {
    ok = false;
    failure = errno;
  }
  if (ok) return true;
  *error = "cannot write " + path + ": " + std::strerror(failure);
  unlink(temp->c_str());
  return false;
}

bool RenameIntoPlace(const std::string& temp, const std::string& path, std::string* error) {
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    *error = "cannot write " + path + ": " + std::strerror(errno);
    unlink(temp.c_str());
    return false;
  }
  SyncFolder(FolderOf(path));
  return true;
}

bool WriteFileAtomically(const std::string& path, const std::function<bool(std::FILE*)>& write,
                         std::string* error) {
  std::string temp;
  return WriteTemporaryFile(path, write, &temp, error) && RenameIntoPlace(temp, path, error);
}

bool IsOwnTemporaryName(std::string_view name) {
  if (name.size() < 1 + kTempMarker.size() + kTempRandomChars || name.front() != '.') {
    return false;
  }
  const std::string_view random = name.substr(name.size() - kTempRandomChars);
  for (const char c : random) {
    if (!IsAlnum(c)) return false;
  }
  const std::string_view rest = name.substr(1, name.size() - 1 - kTempRandomChars);
  if (rest.size() <= kTempMarker.size() ||
      rest.substr(rest.size() - kTempMarker.size()) != kTempMarker) {
    return false;
  }
  const std::string_view target = rest.substr(0, rest.size() - kTempMarker.size());
  for (const std::string_view own : kOwnOutputNames) {
    if (target == own) return true;
  }
  return false;
}

int RemoveOwnTemporaries(const std::string& dir) {
  DIR* folder = opendir(dir.c_str());
  if (folder == nullptr) return 0;
  int removed = 0;
  while (const dirent* entry = readdir(folder)) {
    if (!IsOwnTemporaryName(entry->d_name)) continue;
    struct stat st {};
    // lstat: a symlink or a folder of that shape is not ours, and is left alone.
    if (fstatat(dirfd(folder), entry->d_name, &st, AT_SYMLINK_NOFOLLOW) != 0) continue;
    if (!S_ISREG(st.st_mode)) continue;
    if (unlinkat(dirfd(folder), entry->d_name, 0) == 0) ++removed;
  }
  closedir(folder);
  if (removed > 0) SyncFolder(dir);
  return removed;
}

}  // namespace app
