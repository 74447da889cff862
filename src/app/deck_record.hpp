#pragma once
//! The deck's values as a flat list of "key = value" (run.*, material.*, sample.*, neighbor.*,
//! domain.*, stage.N.*, output.*), recorded in every checkpoint (extras strings "deck.KEY"), and
//! their comparison with a restart's deck: one line per difference, each applied, ignored (with
//! the reason) or refused.
//!
//! Refused: another sample (any sample.* key; the particles are the checkpoint's), an explicit
//! [run] timestep other than the checkpoint's (a restart continues at its checkpoint's Δt), a
//! deck with fewer stages than the checkpoint's position needs, another type for the stage the
//! checkpoint is in. Ignored: neighbor.* (the checkpoint's search continues, so that the lists
//! are rebuilt as the interrupted run built them), material.friction (the checkpoint's μ
//! continues; a stage's friction changes it from that stage on), material.density for the masses
//! (the checkpoint's; the deck's density is still used for inertial numbers), the keys of stages
//! that ended before the checkpoint, the friction of the stage it is in. Applied: the rest
//! (material constants, run.gravity / max_overlap / check_interval, domain.*, output.*, the
//! settings of the stage the checkpoint is in and of the later ones).
#include <map>
#include <string>
#include <vector>

#include "app/config.hpp"

namespace polydem::app {

struct DeckValue {
  std::string key, value;
};

//! The deck's values, in the order of the deck's tables (exact: reals with the fewest digits that read back).
std::vector<DeckValue> deck_values(const RunConfig& config);

//! FNV-1a of deck_values() as 16 hex digits.
std::string deck_hash(const RunConfig& config);

//! The prefix of the deck's values among a checkpoint's extras strings.
constexpr const char* kDeckPrefix = "deck.";

//! Adds deck_values() to `strings` under kDeckPrefix.
void record_deck(const RunConfig& config, std::map<std::string, std::string>& strings);

//! Where a checkpoint stands and what the restart takes from it.
struct CheckpointPosition {
  std::size_t stage = 0;        //!< the stage it was written in (0-based)
  bool stage_complete = false;  //!< written at that stage's end
  double timestep = 0.0;        //!< its Δt
  double friction = 0.0;        //!< its current μ
  long long particles = 0;
};

//! The comparison of a restart's deck with a checkpoint.
struct DeckReview {
  std::vector<std::string> lines;    //!< one per difference (applied / ignored / refused), and notes
  std::vector<std::string> refused;  //!< the refused ones (non-empty: the restart must not go on)
  //! The checkpoint is at the end of the last stage of the run that wrote it, and the deck has
  //! that run's stages: nothing is left to run (a crash between that checkpoint and the exit).
  bool run_complete = false;
};

//! Compares `config` with the values recorded in `recorded` (a checkpoint's extras strings; an
//! older checkpoint without them: a note that the comparison is not possible, and only the checks
//! that need no record: particle count, time step, stage count).
DeckReview review_restart_deck(const RunConfig& config, const std::map<std::string, std::string>& recorded,
                               const CheckpointPosition& at);

}  // namespace polydem::app
