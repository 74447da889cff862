#pragma once
//! Progress on the terminal: whether stdout is a terminal (a progress line, rewritten in place
//! with escape codes, goes only there; logs get plain lines or none), the ETA of a measure of
//! progress, and a reporter for long loops such as sample generation.
#include <chrono>
#include <cstdio>
#include <optional>
#include <string>

namespace polydem::app {

//! Whether stdout is a terminal that a person watches (decided once, then cached). Open MPI's
//! mpirun hands its ranks a pseudo-terminal whatever its own stdout is (a file, a pipe): under it
//! the launcher's stdout is asked instead.
bool stdout_is_terminal();

//! Ends a progress line left on the terminal (nothing when stdout is not a terminal), so that the
//! next line starts clean.
void clear_progress_line();

//! Seconds left until a measure of progress reaches 1, at the average rate it had from `from` (at
//! elapsed 0) to `now` (`elapsed` seconds later): elapsed (1 - now) / (now - from); 0 once it is
//! there; nullopt while it has not moved.
std::optional<double> eta_seconds(double elapsed, double from, double now);

//! Progress of a long loop over `total` items. On a terminal: one line, rewritten at most once a
//! second, cleared by finish(). Elsewhere (a log): a plain line at each tenth of the way, only
//! once the loop has run `quiet_seconds` (short loops leave logs untouched).
class ProgressReporter {
 public:
  ProgressReporter(std::string what, std::size_t total, bool terminal, double quiet_seconds = 2.0,
                   std::FILE* out = stdout);
  void update(std::size_t done);
  //! The end: clears the terminal line; a last line "<what>: <total> in <s> s" if it was long.
  void finish();

 private:
  double elapsed() const;
  std::string what_;
  std::size_t total_;
  bool terminal_;
  double quiet_seconds_;
  std::FILE* out_;
  std::chrono::steady_clock::time_point start_, last_;
  int tenths_shown_ = 0;  //!< plain lines: the tenths already reported
  bool shown_ = false;    //!< something was printed (the final line follows)
};

}  // namespace polydem::app
