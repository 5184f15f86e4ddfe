// libFuzzer: the TressFX (.tfx) reader on arbitrary bytes.
#include "fuzz_common.h"
#include "io/hair_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  hs::io::HairLoadOptions options;
  options.max_points = 1u << 20;  // a fuzz input is at most a few MB; keeps allocations bounded
  hs::fuzz::expect_clean([&] { hs::io::parse_tfx(data, size, "fuzz.tfx", options); });
  return 0;
}
