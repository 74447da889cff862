// Strict TOML input layer. The code that reads the configuration *is* the schema: every query
// on a TableReader records the key it asked for (present or not), and finish() rejects any key
// in the file that nobody asked for, suggesting the nearest asked key. Every error is an
// InputError whose message starts with a location ("file:line:col" or "--set k=v").
//
// Pure host C++17 on purpose (no Kokkos, no toml++ in this header) so that it compiles under
// nvcc_wrapper and so that the rest of the code never sees the TOML library.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace polydem::app {

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Allowed interval for a real value; infinite ends are unbounded.
struct RealRange {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_inclusive = true;
  bool max_inclusive = true;

  static RealRange any() { return {}; }
  static RealRange positive() { return {0.0, inf(), false, true}; }     // (0, inf)
  static RealRange non_negative() { return {0.0, inf(), true, true}; }  // [0, inf)
  static RealRange closed(double a, double b) { return {a, b, true, true}; }
  static RealRange open(double a, double b) { return {a, b, false, false}; }
  static RealRange closed_open(double a, double b) { return {a, b, true, false}; }
  static RealRange open_closed(double a, double b) { return {a, b, false, true}; }
  static RealRange at_least(double a) { return {a, inf(), true, true}; }
  static RealRange above(double a) { return {a, inf(), false, true}; }
  static RealRange at_most(double b) { return {-inf(), b, true, true}; }
  static RealRange below(double b) { return {-inf(), b, true, false}; }

  bool contains(double x) const {
    return (min_inclusive ? x >= min : x > min) && (max_inclusive ? x <= max : x < max);
  }
  // "0 < name", "0 <= name <= 10", "name < 5", or "any finite name".
  std::string describe(const std::string& name) const;

 private:
  static constexpr double inf() { return std::numeric_limits<double>::infinity(); }
};

// Allowed closed interval for an integer value.
struct IntRange {
  int64_t min = std::numeric_limits<int64_t>::min();
  int64_t max = std::numeric_limits<int64_t>::max();

  static IntRange any() { return {}; }
  static IntRange positive() { return {1, std::numeric_limits<int64_t>::max()}; }
  static IntRange non_negative() { return {0, std::numeric_limits<int64_t>::max()}; }
  static IntRange closed(int64_t a, int64_t b) { return {a, b}; }
  static IntRange at_least(int64_t a) { return {a, std::numeric_limits<int64_t>::max()}; }

  bool contains(int64_t x) const { return x >= min && x <= max; }
  std::string describe(const std::string& name) const;
};

namespace detail {
struct TableState;  // toml++ table + the keys asked of it; defined in input_reader.cpp
}  // namespace detail

class TableReader;

class InputDocument {
 public:
  // Missing file -> "cannot open input file 'path'"; bad syntax -> "path:line:col: TOML syntax
  // error: ...".
  static InputDocument parse_file(const std::string& path);
  // `name` stands in for the file name in messages.
  static InputDocument parse_string(const std::string& text, const std::string& name);

  // Command-line override "a.b=value" / "stage.2.steps=100" (integer component = 1-based index
  // into an array of tables). The value is parsed as a TOML value, or else taken as a bare
  // string. Missing intermediate tables are created. Apply all overrides before reading.
  void apply_override(const std::string& assignment);

  // The same reader (and record of asked keys) every call.
  TableReader root();
  const std::string& filename() const;

 private:
  InputDocument() = default;
  std::shared_ptr<detail::TableState> root_;  // also owns the parsed document
};

// A view of one table. Copies share the record of asked keys, and asking for the same sub-table
// twice gives readers that share it too, so finish() sees every query.
class TableReader {
 public:
  bool has(const std::string& key) const;  // does not mark the key as asked

  TableReader table(const std::string& key);  // required sub-table
  std::optional<TableReader> optional_table(const std::string& key);
  size_t array_size(const std::string& key);  // length of an array of tables; 0 if absent
  TableReader array_table(const std::string& key, size_t index0);

  double real(const std::string& key, RealRange r, const std::string& units = "");
  double real(const std::string& key, RealRange r, double default_value,
              const std::string& units = "");
  // Absent or "auto" -> nullopt.
  std::optional<double> real_or_auto(const std::string& key, RealRange r,
                                     const std::string& units = "");

  int64_t integer(const std::string& key, IntRange r);
  int64_t integer(const std::string& key, IntRange r, int64_t default_value);

  std::string choice(const std::string& key, const std::vector<std::string>& allowed);
  std::string choice(const std::string& key, const std::vector<std::string>& allowed,
                     const std::string& default_value);

  std::string string(const std::string& key);
  std::string string(const std::string& key, const std::string& default_value);

  bool boolean(const std::string& key);
  bool boolean(const std::string& key, bool default_value);

  std::array<double, 3> vec3(const std::string& key, RealRange each,
                             std::array<double, 3> default_value, const std::string& units = "");

  std::vector<double> real_list(const std::string& key, RealRange each,
                                const std::string& units = "");  // required, non-empty
  std::vector<int64_t> integer_list(const std::string& key, IntRange each);  // required, non-empty
  //! Required non-empty array of strings, each one of `allowed`.
  std::vector<std::string> choice_list(const std::string& key, const std::vector<std::string>& allowed);
  //! Marks a key as valid in this table without reading it (it is read elsewhere, or optional).
  void declare(const std::string& key);
  //! nullopt when absent (the key still counts as valid).
  std::optional<double> optional_real(const std::string& key, RealRange r, const std::string& units = "");

  // Throws InputError listing every key present in this table that was never asked for.
  // Not recursive: each sub-table reader has its own finish().
  void finish();

  // "file:line:col" or "--set k=v" of `key`; the table's own location if the key is absent.
  std::string where(const std::string& key) const;
  // "" for the root, "material", "stage[2]", "stage[2].wall" (indices 1-based).
  const std::string& path() const;

 private:
  friend class InputDocument;
  explicit TableReader(std::shared_ptr<detail::TableState> s) : s_(std::move(s)) {}
  std::shared_ptr<detail::TableState> s_;
};

}  // namespace polydem::app
