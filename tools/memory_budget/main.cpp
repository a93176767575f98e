// swba_memory_budget: prints the memory budget table (markdown), generated from the
// capacities; `--update FILE` rewrites the table between the markers in FILE
// (docs/memory_budget.md), `--check FILE` exits 1 if FILE's table differs.
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "memory_budget.hpp"

int main(int argc, char** argv) {
  const std::string table = swba::memory_budget::MarkdownTable();
  if (argc == 1) {
    std::fputs(table.c_str(), stdout);
    return 0;
  }
  if (argc != 3) {
    std::fprintf(stderr, "usage: swba_memory_budget [--update FILE | --check FILE]\n");
    return 2;
  }
  const std::string mode = argv[1], path = argv[2];
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string doc = ss.str();
  if (mode == "--check") {
    const bool same = swba::memory_budget::ExtractTable(doc) == table;
    std::fprintf(stderr, "%s: memory table %s\n", path.c_str(), same ? "up to date" : "DIFFERS (run --update)");
    return same ? 0 : 1;
  }
  if (mode != "--update" || !swba::memory_budget::ReplaceTable(&doc, table)) {
    std::fprintf(stderr, "swba_memory_budget: bad mode or markers missing in %s\n", path.c_str());
    return 2;
  }
  std::ofstream out(path);
  out << doc;
  std::fprintf(stderr, "%s: memory table updated\n", path.c_str());
  return out ? 0 : 1;
}
