// Output files that are never left half-written: the bytes go to a temporary file in the
// destination's folder, are flushed to disk (fsync), and only then renamed over the destination.
// A full disk, a file-size limit, a crash or a cancel therefore leaves either the old file or the
// new one, never a truncated file in its place; a failing write is an hs::Error(Status::Io) that
// names the file and the system's reason, and the temporary file is removed.
#pragma once

#include <cstddef>
#include <string>

namespace hs::io {

// Writes `size` bytes to `path` as above. `function` prefixes the message ("write_exr: ...").
void write_file_atomically(const char* function, const std::string& path, const void* data, size_t size);

}  // namespace hs::io
