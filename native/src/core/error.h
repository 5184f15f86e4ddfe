// Internal error type. Everything inside the library throws hs::Error (or a std
// exception); the C API layer (native/src/api) converts it into a status code and
// the thread-local message. Nothing here ever aborts or exits.
#pragma once

#include <new>
#include <stdexcept>
#include <string>

namespace hs {

// Mirrors HSStatus in hairshadow.h (kept in sync by a static_assert in api/).
enum class Status : int {
  Ok = 0,
  InvalidArgument = 1,   // bad value, bad handle, NaN input, unknown name
  OutOfMemory = 2,       // allocation failed or a stated memory limit would be exceeded
  Unsupported = 3,       // backend or feature not available
  InvalidOperation = 4,  // call in the wrong order (e.g. evaluate before build)
  Io = 5,                // file missing, truncated or corrupt
  Cancelled = 6,         // hsContextCancel() was called during the work
  Internal = 7,          // a bug: an unexpected exception
};

class Error : public std::runtime_error {
 public:
  Error(Status status, const std::string& message) : std::runtime_error(message), status_(status) {}
  Status status() const noexcept { return status_; }

 private:
  Status status_;
};

[[noreturn]] inline void fail(Status status, const std::string& message) { throw Error(status, message); }

// A stated limit (memory_limit_mb) would be exceeded: Status::OutOfMemory, which a caller holding
// kept state may answer by dropping it and trying again (unlike a failed allocation or an injected
// fault, which it passes on).
class OverMemoryLimit : public Error {
 public:
  explicit OverMemoryLimit(const std::string& message) : Error(Status::OutOfMemory, message) {}
};
[[noreturn]] inline void fail_over_limit(const std::string& message) { throw OverMemoryLimit(message); }

// Runs `work`, turning an allocation failure into Status::OutOfMemory with `what` as the message
// (loaders use it: a file may pass every size check and still not fit).
template <class Work>
auto guard_allocation(const std::string& what, const Work& work) -> decltype(work()) {
  try {
    return work();
  } catch (const std::bad_alloc&) {
    fail(Status::OutOfMemory, what);
  }
}

}  // namespace hs
