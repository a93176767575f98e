// The stamps column of an ASL (EuRoC) data.csv, as the tests of the replay read it.
#pragma once

#include <fstream>
#include <string>
#include <vector>

namespace swba::test {

inline std::vector<long long> CsvStamps(const std::string& path) {
  std::ifstream in(path);
  std::vector<long long> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    out.push_back(std::stoll(line.substr(0, line.find(','))));
  }
  return out;
}

}  // namespace swba::test
