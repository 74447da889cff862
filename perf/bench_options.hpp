#pragma once
// Command-line helpers shared by the benchmarks in perf/.
#include <sstream>
#include <string>
#include <vector>

namespace polydem::bench {

//! "1e4,1e5" -> {1e4, 1e5}.
inline std::vector<double> parse_list(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) v.push_back(std::stod(item));
  return v;
}

}  // namespace polydem::bench
