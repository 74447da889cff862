#include "io/checkpoint_writer.hpp"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <stdexcept>

#include "io/atomic_file.hpp"
#include "run/rank_reduce.hpp"

namespace polydem::app {

namespace {

namespace fs = std::filesystem;

const std::regex& checkpoint_pattern() {
  static const std::regex pattern(R"(checkpoint_(\d+)\.h5)");
  return pattern;
}

}  // namespace

CheckpointWriter::CheckpointWriter(std::string directory, int keep, MPI_Comm comm)
    : directory_(std::move(directory)), keep_(keep), comm_(comm) {
  if (keep_ < 1) throw std::invalid_argument("CheckpointWriter: keep at least one checkpoint");
  int rank = 0;
  MPI_Comm_rank(comm_, &rank);
  if (rank == 0) create_output_directory(directory_);
}

std::string CheckpointWriter::file_name(std::int64_t step) {
  char name[64];
  std::snprintf(name, sizeof name, "checkpoint_%010lld.h5", static_cast<long long>(step));
  return name;
}

std::string CheckpointWriter::write(const SimulationState& state, const ContactModule& contacts,
                                    const CheckpointExtras& extras) {
  const std::string name = file_name(state.step);
  const std::string path = directory_ + "/" + name;
#if defined(__GLIBC__)
  // The checkpoint is a run's memory peak (the file is built in memory): the free holes that
  // rebuilds leave in the heap (glibc keeps arrays below 32 MiB there and reuses the holes at the
  // next rebuild) go back to the system first, or they would stay resident under the file:
  // ~100 bytes a particle of a 1e6-particle run's peak (perf/RESULTS.md, "Memory").
  malloc_trim(0);
#endif
  const int ranks = ranks_of(comm_);
  int rank = 0;
  MPI_Comm_rank(comm_, &rank);
  write_checkpoint_file(path, state, contacts, extras, comm_);
  if (rank == 0) {
  {
    AtomicFile latest(directory_ + "/latest");
    latest.stream() << name << "\n";
    latest.commit();
  }
  // Oldest first; everything but the newest keep_ goes, and so do temporary files that a killed
  // write left behind (never the one named by `latest`, which is complete).
  std::vector<std::pair<std::int64_t, fs::path>> found;
  for (const auto& entry : fs::directory_iterator(directory_)) {
    const std::string file = entry.path().filename().string();
    std::smatch m;
    if (std::regex_match(file, m, checkpoint_pattern())) {
      found.emplace_back(std::stoll(m[1].str()), entry.path());
    } else if (file.rfind("checkpoint_", 0) == 0 && file.find(".h5.tmp.") != std::string::npos) {
      std::error_code ignored;
      fs::remove(entry.path(), ignored);
    }
  }
  std::sort(found.begin(), found.end());
  for (std::size_t k = 0; k + static_cast<std::size_t>(keep_) < found.size(); ++k)
    if (found[k].second.filename() != name) fs::remove(found[k].second);
  }
  if (ranks > 1) MPI_Barrier(comm_);  // the file and `latest` exist before any rank goes on
  return path;
}

CheckpointOutput::CheckpointOutput(std::shared_ptr<CheckpointWriter> writer, std::int64_t interval_steps,
                                   std::shared_ptr<ContactModule> contacts, ExtrasSource extras)
    : writer_(std::move(writer)), interval_(interval_steps), contacts_(std::move(contacts)),
      extras_(std::move(extras)) {
  if (interval_ <= 0) throw std::invalid_argument("CheckpointOutput: the interval must be at least one step");
}

void CheckpointOutput::end_of_step(SimulationState& state) {
  if (state.step % interval_ != 0) return;
  // The run goes on as it would without the checkpoint: a restart on this decomposition gets
  // every rank's lists and ghosts back (/rank_local) and needs no rebuild.
  writer_->write(state, *contacts_, extras_ ? extras_(state) : CheckpointExtras{});
}

std::string latest_checkpoint(const std::string& directory) {
  const std::string pointer = directory + "/latest";
  std::ifstream in(pointer);
  std::string name;
  if (!(in >> name) || name.empty())
    throw std::runtime_error("no checkpoint in '" + directory + "' ('" + pointer + "' is missing or empty)");
  return directory + "/" + name;
}

}  // namespace polydem::app

namespace polydem::app {

std::vector<std::string> intact_checkpoints(const std::string& directory, const std::string& except) {
  std::vector<std::pair<std::int64_t, std::string>> found;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(directory, ec)) {
    std::smatch m;
    const std::string file = entry.path().filename().string();
    if (!std::regex_match(file, m, checkpoint_pattern())) continue;
    if (fs::equivalent(entry.path(), except, ec)) continue;
    found.emplace_back(std::stoll(m[1].str()), (fs::path(directory) / file).string());
  }
  std::sort(found.rbegin(), found.rend());
  std::vector<std::string> intact;
  for (const auto& [step, path] : found) {
    try {
      load_checkpoint(path);
      intact.push_back(path);
    } catch (const std::exception&) {
      // damaged too: not offered
    }
  }
  return intact;
}

std::string restart_alternatives(const std::string& damaged) {
  const fs::path parent = fs::path(damaged).parent_path();
  const std::string directory = parent.empty() ? std::string(".") : parent.string();
  const std::vector<std::string> intact = intact_checkpoints(directory, damaged);
  if (intact.empty()) return "; no other intact checkpoint in '" + directory + "'";
  std::string list;
  for (const std::string& p : intact) list += (list.empty() ? "" : ", ") + p;
  return "; intact older checkpoint" + std::string(intact.size() > 1 ? "s: " : ": ") + list +
         "; restart from one with --restart " + intact.front();
}

}  // namespace polydem::app
