// libFuzzer: the cyHair (.hair) reader on arbitrary bytes.
#include "fuzz_common.h"
#include "io/hair_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  hs::io::HairLoadOptions options;
  options.max_points = 1u << 20;
  hs::fuzz::expect_clean([&] { hs::io::parse_cyhair(data, size, "fuzz.hair", options); });
  return 0;
}
