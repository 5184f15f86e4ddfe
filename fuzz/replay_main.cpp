// Runs a fuzz target's LLVMFuzzerTestOneInput on every file in the folders given, so the seed
// corpora and every saved crash reproducer (fuzz/regressions/<target>/) replay as ordinary tests
// in every build, with or without libFuzzer (ctest fuzz.replay.*). A finding aborts, failing the
// test; a folder that does not exist is skipped.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int main(int argc, char** argv) {
  int files = 0;
  for (int i = 1; i < argc; ++i) {
    if (!std::filesystem::is_directory(argv[i])) continue;
    for (const auto& entry : std::filesystem::directory_iterator(argv[i])) {
      if (!entry.is_regular_file()) continue;
      std::ifstream f(entry.path(), std::ios::binary);
      const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      std::printf("replay %s (%zu bytes)\n", entry.path().c_str(), bytes.size());
      std::fflush(stdout);
      LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
      ++files;
    }
  }
  std::printf("%d inputs replayed, no finding\n", files);
  return files > 0 ? 0 : 1;  // an empty corpus is a broken test, not a pass
}
