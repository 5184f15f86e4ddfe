// Shared by the libFuzzer targets: what counts as a finding. A reader may refuse any input, but
// only with an hs::Error that has a real status (never Internal, which marks a library bug) and a
// message; any other exception, a crash, a sanitizer report, a leak or a hang is a finding.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <new>
#include <string>

#include "core/error.h"

namespace hs::fuzz {

[[noreturn]] inline void finding(const char* what, const char* detail) {
  std::fprintf(stderr, "FUZZ FINDING: %s: %s\n", what, detail);
  std::abort();
}

// Runs `fn`; a clean refusal passes, everything else aborts (libFuzzer saves the input).
template <class Fn>
void expect_clean(const Fn& fn) {
  try {
    fn();
  } catch (const hs::Error& e) {
    if (e.status() == hs::Status::Internal) finding("internal error", e.what());
    if (!*e.what()) finding("empty message", "");
  } catch (const std::bad_alloc&) {
    finding("std::bad_alloc escaped", "an allocation failure must become Status::OutOfMemory");
  } catch (const std::exception& e) {
    finding("foreign exception escaped", e.what());
  }
}

}  // namespace hs::fuzz
