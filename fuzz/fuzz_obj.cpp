// libFuzzer: the Wavefront OBJ reader on arbitrary text, both up axes.
#include "fuzz_common.h"
#include "io/obj_loader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  hs::fuzz::expect_clean([&] { hs::io::parse_obj(text, "fuzz.obj", hs::io::UpAxis::Z); });
  hs::fuzz::expect_clean([&] { hs::io::parse_obj(text, "fuzz.obj", hs::io::UpAxis::Y); });
  return 0;
}
