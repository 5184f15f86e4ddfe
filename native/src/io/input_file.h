// Opening an input file the way every loader of io/ does (hair files, OBJ meshes, scene files):
// opened for binary reading, closed by its handle, and refused with Status::Io naming the path
// when it cannot be opened, is not a regular file (fopen also opens directories), or its size
// cannot be read.
#pragma once

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>

#include "core/error.h"

namespace hs::io {

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};
using InputFile = std::unique_ptr<std::FILE, FileCloser>;

// `path` opened for reading. Throws Status::Io.
inline InputFile open_input_file(const std::string& path) {
  errno = 0;
  InputFile file(std::fopen(path.c_str(), "rb"));
  if (!file) fail(Status::Io, "cannot open '" + path + "': " + std::strerror(errno));
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error))
    fail(Status::Io, "cannot read '" + path + "': not a regular file");
  return file;
}

// The size in bytes of a file open_input_file accepted. Throws Status::Io.
inline uint64_t input_file_size(const std::string& path) {
  std::error_code error;
  const uint64_t size = std::filesystem::file_size(path, error);
  if (error) fail(Status::Io, "cannot read '" + path + "': " + error.message());
  return size;
}

}  // namespace hs::io
