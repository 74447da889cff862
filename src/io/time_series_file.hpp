#pragma once
//! The diagnostics time series (the rows of thermo.csv) also as HDF5, for analysis scripts that
//! prefer typed columns: DIR/series.h5 holds group /series with one float64 dataset per column
//! (the names of thermo.csv's header, in its order; length = rows) and attributes `columns`
//! (the names, comma-separated) and `rows`.
//!
//! The rows live in memory (on the rank that writes thermo.csv) and the file is rewritten
//! atomically (temporary name, fsync, rename): at most every `min_seconds` of wall time while
//! rows come in, and whenever write() is called (end of every stage, a stop). thermo.csv stays
//! the primary record, appended line by line; a restart truncates it to the checkpoint's step
//! and rebuilds the series from it, so the two never disagree.
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace polydem::app {

class TimeSeriesFile {
 public:
  TimeSeriesFile(std::string path, double min_seconds = 10.0);

  //! Adopts the rows of a CSV time series (header = column names; numeric rows), e.g. thermo.csv
  //! after a restart truncated it. A missing file adopts nothing.
  void adopt_csv(const std::string& csv_path);
  //! Adds a row; the first row fixes the column names, later rows must have the same.
  void append(const std::vector<std::string>& names, const std::vector<double>& values);
  //! Rewrites the file if rows came in and min_seconds passed since the last write.
  void write_if_due();
  //! Rewrites the file now if it lacks any row.
  void write();

  const std::string& path() const { return path_; }
  std::size_t rows() const { return rows_; }

 private:
  std::string path_;
  double min_seconds_;
  std::vector<std::string> names_;
  std::vector<std::vector<double>> columns_;
  std::size_t rows_ = 0, rows_written_ = 0;
  std::chrono::steady_clock::time_point last_write_;
};

//! Which rows a run continued at step `max_step` keeps: those of earlier steps, and those of that
//! step whose integer column `stage_column` (1-based stage numbers) is at most `max_stage`. A
//! stage boundary has rows of two stages at one step (the end of one, the start of the next);
//! the continued run writes those of the stages after `max_stage` again. stage_column < 0: every
//! row of that step is kept.
struct RowsToKeep {
  int step_column = 0;
  std::int64_t max_step = 0;
  int stage_column = -1;
  std::int64_t max_stage = 0;
};

//! Lines of the CSV file `path` after its header that `keep` keeps (a restart drops what the
//! interrupted run wrote after its checkpoint). A missing file gives none.
std::vector<std::string> csv_rows_up_to(const std::string& path, const RowsToKeep& keep);

//! Rewrites the CSV file `path` atomically with its header and the rows that `keep` keeps.
void truncate_csv_after_step(const std::string& path, const RowsToKeep& keep);

}  // namespace polydem::app
