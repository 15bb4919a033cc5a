// The corpus regression: a fuzz target's LLVMFuzzerTestOneInput linked with this main instead
// of libFuzzer, so the ordinary (g++) build runs every file of the target's corpus directories
// through it, in name order. A finding aborts, as under the fuzzer. Usage:
//   fuzz_corpus_<target> DIR...
// Fails when a directory is missing or no directory holds a file.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR...\n", argv[0]);
    return 2;
  }
  std::size_t files = 0;
  for (int a = 1; a < argc; ++a) {
    const fs::path dir = argv[a];
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) {
      std::fprintf(stderr, "%s: %s is not a directory (valid: a corpus directory)\n", argv[0],
                   argv[a]);
      return 2;
    }
    std::vector<fs::path> paths;
    for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
      if (e.is_regular_file()) paths.push_back(e.path());
    }
    std::sort(paths.begin(), paths.end());
    for (const fs::path& p : paths) {
      std::ifstream in(p, std::ios::binary);
      if (!in.is_open()) {
        std::fprintf(stderr, "%s: cannot read %s\n", argv[0], p.c_str());
        return 2;
      }
      // A buffer of exactly the file's size, as libFuzzer passes it (a sanitizer build then
      // reports a read past its end).
      const std::vector<std::uint8_t> input((std::istreambuf_iterator<char>(in)),
                                            std::istreambuf_iterator<char>());
      LLVMFuzzerTestOneInput(input.data(), input.size());
      ++files;
    }
  }
  if (files == 0) {
    std::fprintf(stderr, "%s: no corpus files in the directories given\n", argv[0]);
    return 1;
  }
  std::printf("%s: %zu corpus files passed\n", argv[0], files);
  return 0;
}
