#include "io/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "core/error.h"

namespace hs::io {
namespace {

std::string reason(int err) { return std::strerror(err); }

// ".name.tmp-<pid>-<n>" beside the destination: same file system, so the rename is atomic.
std::string temp_path_for(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  const std::filesystem::path p(path);
  const std::string name = "." + p.filename().string() + ".tmp-" + std::to_string(getpid()) + "-" +
                           std::to_string(counter.fetch_add(1));
  return (p.parent_path() / name).string();
}

}  // namespace

void write_file_atomically(const char* function, const std::string& path, const void* data, size_t size) {
  const std::string where = std::string(function) + ": cannot write '" + path + "': ";
  if (path.empty()) fail(Status::InvalidArgument, std::string(function) + ": the output path is empty");
  const std::string temp = temp_path_for(path);
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) {
    const int err = errno;
    fail(Status::Io, where + "cannot create a file in its folder (" + reason(err) + ")");
  }
  const auto give_up = [&](const std::string& what, int err) {
    ::close(fd);
    ::unlink(temp.c_str());
    fail(Status::Io, where + what + " (" + reason(err) + "); " +
                         (std::filesystem::exists(path) ? "the existing file is unchanged" : "no file was written"));
  };
  const char* bytes = static_cast<const char*>(data);
  for (size_t done = 0; done < size;) {
    const ssize_t n = ::write(fd, bytes + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) give_up("writing failed after " + std::to_string(done) + " of " + std::to_string(size) + " bytes", errno);
    if (n == 0) give_up("writing made no progress", EIO);
    done += size_t(n);
  }
  if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) give_up("flushing to disk failed", errno);
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    fail(Status::Io, where + "closing failed (" + reason(err) + ")");
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    fail(Status::Io, where + "renaming the finished file into place failed (" + reason(err) + ")");
  }
}

}  // namespace hs::io
