// The regression replay of a fuzz target in the ordinary test suite (tests/fuzz.cmake):
// runs LLVMFuzzerTestOneInput over every file of the folders given (the committed corpus
// and the crash inputs of tests/fuzz/regressions/<target>/). A broken invariant aborts, so
// ctest fails; a folder that is missing or a corpus that is empty fails too.
#include <dirent.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR [REGRESSION_DIR]...\n", argv[0]);
    return 2;
  }
  std::size_t total = 0;
  for (int a = 1; a < argc; ++a) {
    DIR* dir = ::opendir(argv[a]);
    if (dir == nullptr) {
      std::fprintf(stderr, "fuzz replay: cannot open %s\n", argv[a]);
      return 1;
    }
    std::vector<std::string> files;
    while (const dirent* e = ::readdir(dir)) {
      if (e->d_name[0] == '.') continue;  // ., .., .gitkeep
      const std::string path = std::string(argv[a]) + "/" + e->d_name;
      struct stat st {};
      if (::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode)) files.push_back(path);
    }
    ::closedir(dir);
    std::sort(files.begin(), files.end());
    if (a == 1 && files.empty()) {
      std::fprintf(stderr, "fuzz replay: the corpus %s is empty\n", argv[a]);
      return 1;
    }
    for (const std::string& path : files) {
      std::ifstream in(path, std::ios::binary);
      const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      std::fprintf(stderr, "fuzz replay: %s (%zu bytes)\n", path.c_str(), bytes.size());
      // A copy of exactly the file's size, as libFuzzer passes it (ASan sees any overrun).
      std::vector<std::uint8_t> input(bytes.begin(), bytes.end());
      static std::uint8_t none = 0;  // libFuzzer never passes null, even for an empty input
      (void)LLVMFuzzerTestOneInput(input.empty() ? &none : input.data(), input.size());
      ++total;
    }
  }
  std::printf("fuzz replay: %zu inputs, no invariant broken\n", total);
  return 0;
}
