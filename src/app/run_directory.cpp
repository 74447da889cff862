#include "app/run_directory.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <stdexcept>

#include "io/atomic_file.hpp"

namespace polydem::app {

namespace {
namespace fs = std::filesystem;

std::string unquote(std::string v) {
  const auto b = v.find_first_not_of(" \t"), e = v.find_last_not_of(" \t\r");
  if (b == std::string::npos) return "";
  v = v.substr(b, e - b + 1);
  if (v.size() >= 2 && v.front() == '"' && v.back() == '"') v = v.substr(1, v.size() - 2);
  return v;
}
}  // namespace

std::string fnv1a_hex(const void* data, std::size_t bytes, std::uint64_t seed) {
  std::uint64_t h = seed;
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t k = 0; k < bytes; ++k) h = (h ^ p[k]) * 1099511628211ULL;
  char out[17];
  std::snprintf(out, sizeof out, "%016llx", static_cast<unsigned long long>(h));
  return out;
}

std::string new_run_id() {
  std::random_device device;
  const std::uint64_t parts[3] = {
      static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count()),
      static_cast<std::uint64_t>(::getpid()),
      (static_cast<std::uint64_t>(device()) << 32) ^ static_cast<std::uint64_t>(device())};
  return fnv1a_hex(parts, sizeof parts);
}

std::optional<RunIdentity> read_run_identity(const std::string& directory) {
  const fs::path path = fs::path(directory) / kRunIdentityFile;
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("run directory: cannot read '" + path.string() + "'");
  RunIdentity id;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    const std::string key = unquote(line.substr(0, eq)), value = unquote(line.substr(eq + 1));
    if (key == "run_id") id.run_id = value;
    else if (key == "deck") id.deck = value;
    else if (key == "deck_hash") id.deck_hash = value;
    else if (key == "sample_hash") id.sample_hash = value;
    else if (key == "particles") id.particles = std::atoll(value.c_str());
  }
  if (id.run_id.empty())
    throw std::runtime_error("run directory: '" + path.string() + "' has no run_id (damaged?); remove it, or start "
                             "afresh with --overwrite");
  return id;
}

void write_run_identity(const std::string& directory, const RunIdentity& id) {
  AtomicFile file((fs::path(directory) / kRunIdentityFile).string());
  std::ostream& out = file.stream();
  out << "# polydem run identity: this directory holds the outputs of this run only (README, Running).\n"
      << "# A restart from a checkpoint of another run is refused; --overwrite clears the directory.\n"
      << "run_id = \"" << id.run_id << "\"\n"
      << "deck = \"" << id.deck << "\"\n"
      << "deck_hash = \"" << id.deck_hash << "\"\n"
      << "sample_hash = \"" << id.sample_hash << "\"\n"
      << "particles = " << id.particles << "\n";
  file.commit();
}

bool is_polydem_output(const std::string& name) {
  static const std::regex pattern(
      R"((initial\.data|final\.data|thermo\.csv|series\.h5|force_distribution\.csv|connectivity\.csv|polydem\.xmf|)"
      R"(latest|run\.toml|checkpoint_\d+\.h5|snapshot_\d+\.h5|dump_\d+\.csv)(\.tmp\..*)?)");
  return std::regex_match(name, pattern);
}

std::vector<std::string> polydem_outputs(const std::string& directory) {
  std::vector<std::string> found;
  std::error_code ec;
  if (!fs::is_directory(directory, ec)) return found;
  for (const auto& entry : fs::directory_iterator(directory, ec)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory(ec) && is_polydem_output(name)) found.push_back(name);
  }
  std::sort(found.begin(), found.end());
  return found;
}

void remove_outputs(const std::string& directory, const std::vector<std::string>& names) {
  for (const std::string& name : names) {
    std::error_code ec;
    fs::remove(fs::path(directory) / name, ec);
    if (ec)
      throw std::runtime_error("--overwrite: cannot remove '" + (fs::path(directory) / name).string() +
                               "': " + ec.message());
  }
}

}  // namespace polydem::app
