#pragma once
//! The run directory: an output directory belongs to one run. A fresh run records its identity in
//! DIR/run.toml (written atomically: run id, deck file, a hash of the deck's values and one of the
//! sample), and every checkpoint carries the run id (its extras, string "run_id"). A fresh run
//! refuses a directory that holds polydem outputs unless --overwrite clears them; a restart
//! refuses a checkpoint whose run id is not the directory's.
//!
//! polydem's outputs, the only files --overwrite removes: initial.data, final.data, thermo.csv,
//! series.h5, force_distribution.csv, connectivity.csv, polydem.xmf, latest, run.toml,
//! checkpoint_STEP.h5, snapshot_STEP.h5, dump_STEP.csv, and the temporary files of their atomic
//! writes (NAME.tmp.*). Anything else in the directory is left alone.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace polydem::app {

//! The contents of DIR/run.toml.
struct RunIdentity {
  std::string run_id;       //!< 16 hex digits, new for every fresh run
  std::string deck;         //!< the input file of the run that made the directory
  std::string deck_hash;    //!< FNV-1a of the deck's values (deck_record.hpp), hex
  std::string sample_hash;  //!< FNV-1a of the initial particles' ids, radii, masses, positions, hex
  std::int64_t particles = 0;
};

//! The name of the identity file inside a run directory.
constexpr const char* kRunIdentityFile = "run.toml";

//! A new run id: 16 hex digits from the clock, the process id and std::random_device.
std::string new_run_id();

//! FNV-1a, 64 bits, as 16 hex digits.
std::string fnv1a_hex(const void* data, std::size_t bytes, std::uint64_t seed = 1469598103934665603ULL);

//! DIR/run.toml, or nullopt when there is none. Throws std::runtime_error naming the file when
//! it exists but has no run_id.
std::optional<RunIdentity> read_run_identity(const std::string& directory);

//! Writes DIR/run.toml atomically (the directory must exist).
void write_run_identity(const std::string& directory, const RunIdentity& identity);

//! polydem's outputs present in `directory` (file names, sorted); empty when it does not exist.
std::vector<std::string> polydem_outputs(const std::string& directory);

//! Whether `name` (a file name, no directory) is one of polydem's outputs.
bool is_polydem_output(const std::string& name);

//! Removes `names` from `directory` (polydem_outputs()); throws std::runtime_error naming the
//! file that could not be removed.
void remove_outputs(const std::string& directory, const std::vector<std::string>& names);

}  // namespace polydem::app
