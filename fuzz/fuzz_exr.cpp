// libFuzzer: the deep EXR reader (and the flat one) on arbitrary bytes, through a scratch file as
// the readers take paths. OpenEXR itself is not instrumented (Debian's build); what is fuzzed is
// our use of it: exceptions it throws must become a clean hs::Error, and what it returns must be
// checked before use.
#include "fuzz_common.h"
#include "fuzz_temp.h"
#include "io/exr_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = hs::fuzz::write_scratch("input.exr", data, size);
  constexpr size_t kLimit = size_t(64) << 20;  // what a fuzz input may decode to
  hs::fuzz::expect_clean([&] { hs::io::read_deep_exr(path, kLimit); });
  hs::fuzz::expect_clean([&] { hs::io::read_exr(path, kLimit); });
  return 0;
}
