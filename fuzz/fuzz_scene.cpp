// libFuzzer: the JSON scene format with the files it references. The input is the JSON text, then
// optionally a NUL byte and the bytes of one more file, which is written to the scene's folder as
// hair.tfx, hair.hair and mesh.obj (the seeds reference those names), so a scene's references to
// hair and mesh files reach the readers with fuzzed contents.
#include <cstring>

#include "fuzz_common.h"
#include "fuzz_temp.h"
#include "io/scene_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const char* text = reinterpret_cast<const char*>(data);
  const void* nul = std::memchr(data, 0, size);
  const size_t json_size = nul ? size_t(static_cast<const uint8_t*>(nul) - data) : size;
  if (nul) {
    const uint8_t* file = data + json_size + 1;
    const size_t file_size = size - json_size - 1;
    for (const char* name : {"hair.tfx", "hair.hair", "mesh.obj"}) hs::fuzz::write_scratch(name, file, file_size);
  }
  const std::string json(text, json_size);
  hs::fuzz::expect_clean([&] { hs::io::parse_scene_json(json, hs::fuzz::scratch_dir().string(), "fuzz.json"); });
  return 0;
}
