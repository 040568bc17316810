#include "planner/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace vap::planner {

namespace {

// "WHAT: strerror(errno)"; errno is read before anything else can change it.
std::string errno_text(const std::string& what) {
  const int err = errno;
  return what + ": " + std::strerror(err);
}

// Unique within the process (pid + counter), so that two threads saving the
// same file at once never share a temporary file.
std::string temporary_name(const std::filesystem::path& path) {
  static std::atomic<unsigned> counter{0};
  const std::string name = "." + path.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                           std::to_string(counter.fetch_add(1));
  return (path.parent_path() / name).string();
}

std::string write_all(int fd, std::string_view text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno_text("write");
    if (n == 0) return "write: no progress (file system full?)";
    done += static_cast<std::size_t>(n);
  }
  return "";
}

std::string fsync_folder(const std::string& folder) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return errno_text("open the folder");
  std::string why = ::fsync(fd) == 0 ? "" : errno_text("fsync the folder");
  ::close(fd);
  return why;
}

}  // namespace

std::string write_file_atomic(const std::string& path, std::string_view text) {
  const std::filesystem::path target(path);
  if (target.filename().empty()) return path + ": not a file name";
  const std::string folder = target.has_parent_path() ? target.parent_path().string() : ".";
  const std::string temporary = temporary_name(target);
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return path + ": " + errno_text("create " + temporary);

  std::string why;
  struct stat old {};
  if (::lstat(path.c_str(), &old) == 0 && S_ISREG(old.st_mode) && ::fchmod(fd, old.st_mode & 07777) != 0) {
    why = errno_text("keep the permissions");
  }
  if (why.empty()) why = write_all(fd, text);
  if (why.empty() && ::fsync(fd) != 0) why = errno_text("fsync");
  if (::close(fd) != 0 && why.empty()) why = errno_text("close");
  if (why.empty() && std::rename(temporary.c_str(), path.c_str()) != 0) why = errno_text("rename");
  if (!why.empty()) {
    ::unlink(temporary.c_str());
    return path + ": " + why;
  }
  // The rename is durable only once the folder's entry is on disk.
  why = fsync_folder(folder);
  return why.empty() ? "" : path + ": " + why;
}

}  // namespace vap::planner
