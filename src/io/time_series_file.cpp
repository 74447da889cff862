#include "io/time_series_file.hpp"

#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "io/atomic_file.hpp"
#include "io/hdf5_io.hpp"

namespace polydem::app {

namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> fields;
  std::istringstream in(line);
  std::string field;
  while (std::getline(in, field, ',')) fields.push_back(field);
  return fields;
}

}  // namespace

TimeSeriesFile::TimeSeriesFile(std::string path, double min_seconds)
    : path_(std::move(path)), min_seconds_(min_seconds), last_write_(std::chrono::steady_clock::now()) {}

void TimeSeriesFile::adopt_csv(const std::string& csv_path) {
  std::ifstream in(csv_path);
  std::string header;
  if (!std::getline(in, header)) return;
  const std::vector<std::string> names = split(header);
  std::string line;
  while (std::getline(in, line)) {
    const std::vector<std::string> fields = split(line);
    if (fields.size() != names.size()) continue;  // a line cut short by a crash
    std::vector<double> values;
    for (const std::string& f : fields) values.push_back(std::stod(f));
    append(names, values);
  }
}

void TimeSeriesFile::append(const std::vector<std::string>& names, const std::vector<double>& values) {
  if (names.size() != values.size()) throw std::logic_error("time series: row and names differ in length");
  if (names_.empty()) {
    names_ = names;
    columns_.assign(names.size(), {});
  } else if (names != names_) {
    throw std::logic_error("time series " + path_ + ": columns changed between rows");
  }
  for (std::size_t c = 0; c < values.size(); ++c) columns_[c].push_back(values[c]);
  ++rows_;
}

void TimeSeriesFile::write_if_due() {
  if (rows_ == rows_written_) return;
  const auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_write_).count() >= min_seconds_) write();
}

void TimeSeriesFile::write() {
  if (rows_ == rows_written_ && rows_ > 0) return;
  const std::string temporary = h5::temporary_name(path_, MPI_COMM_NULL);
  {
    h5::File f = h5::File::create(temporary, MPI_COMM_NULL, path_);
    std::string joined;
    for (const std::string& n : names_) joined += (joined.empty() ? "" : ",") + n;
    const h5::Handle g = f.create_group("series");
    h5::write_attribute(f, g, "columns", joined);
    h5::write_attribute(f, g, "rows", static_cast<std::int64_t>(rows_));
    const h5::RowBlock block{0, static_cast<std::int64_t>(rows_), static_cast<std::int64_t>(rows_)};
    for (std::size_t c = 0; c < names_.size(); ++c) h5::write_rows(f, g, names_[c], block, 1, columns_[c].data());
    f.close();
  }
  h5::publish(temporary, path_, MPI_COMM_NULL);
  rows_written_ = rows_;
  last_write_ = std::chrono::steady_clock::now();
}

std::vector<std::string> csv_rows_up_to(const std::string& path, const RowsToKeep& keep) {
  std::vector<std::string> rows;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return rows;  // header (or nothing)
  const int last_column = std::max(keep.step_column, keep.stage_column);
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::vector<std::string> field;
    std::string f;
    for (int c = 0; c <= last_column && std::getline(fields, f, ','); ++c) field.push_back(f);
    try {
      if (static_cast<int>(field.size()) <= last_column) continue;  // cut short by a crash mid-write
      const std::int64_t step = std::stoll(field[static_cast<std::size_t>(keep.step_column)]);
      bool kept = step < keep.max_step;
      if (step == keep.max_step)
        kept = keep.stage_column < 0 ||
               std::stod(field[static_cast<std::size_t>(keep.stage_column)]) <= static_cast<double>(keep.max_stage);
      if (kept) rows.push_back(line);
    } catch (const std::exception&) {
      // a line cut short by a crash mid-write: dropped
    }
  }
  return rows;
}

void truncate_csv_after_step(const std::string& path, const RowsToKeep& keep) {
  std::string header;
  {
    std::ifstream in(path);
    if (!std::getline(in, header)) return;
  }
  const std::vector<std::string> rows = csv_rows_up_to(path, keep);
  AtomicFile file(path);
  file.stream() << header << "\n";
  for (const std::string& row : rows) file.stream() << row << "\n";
  file.commit();
}

}  // namespace polydem::app
