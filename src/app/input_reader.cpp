// Strict TOML input layer; see input_reader.hpp for the contract.
#include "app/input_reader.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <tuple>

namespace polydem::app {

namespace detail {
struct DocumentData {
  std::string filename;
  toml::table root;
};

struct TableState {
  std::shared_ptr<DocumentData> doc;  // keeps the toml tree alive as long as any reader
  toml::table* tbl = nullptr;
  std::string path;                   // "" for the root, "stage[2].wall", ...
  std::string loc;                    // where the table itself was defined, for "missing" errors
  std::vector<std::string> asked;     // in asking order, so "valid keys" reads like the code
  std::map<std::string, std::shared_ptr<TableState>> children;  // same sub-table -> same record
};
}  // namespace detail

namespace {
using detail::TableState;

[[noreturn]] void fail(const std::string& msg) { throw InputError(msg); }

std::string fmt_real(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.15g", x);
  return buf;
}

bool is_set_origin(const std::string& s) { return s.rfind("--set ", 0) == 0; }

// Values from --set carry their origin as the source path, so one formatter covers both.
std::string format_loc(const toml::source_region& r, const std::string& fallback) {
  if (r.path && is_set_origin(*r.path)) return *r.path;
  if (r.begin.line == 0) return fallback;
  return (r.path ? *r.path : fallback) + ":" + std::to_string(r.begin.line) + ":" +
         std::to_string(r.begin.column);
}

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "table";
    case toml::node_type::array: return "array";
    case toml::node_type::string: return "string";
    case toml::node_type::integer: return "integer";
    case toml::node_type::floating_point: return "float";
    case toml::node_type::boolean: return "boolean";
    case toml::node_type::date: return "date";
    case toml::node_type::time: return "time";
    case toml::node_type::date_time: return "date-time";
    default: return "nothing";
  }
}

std::string show(const toml::node& n) {
  if (auto v = n.as_string()) return "\"" + v->get() + "\"";
  if (auto v = n.as_floating_point()) return fmt_real(v->get());
  if (n.is_table()) return "{...}";
  std::ostringstream os;
  n.visit([&](const auto& v) { os << v; });
  return os.str();
}

std::string units_suffix(const std::string& units) {
  return units.empty() ? "" : " (in " + units + ")";
}

std::string quoted_list(const std::vector<std::string>& v, const char* q) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + std::string(q) + x + q;
  return s;
}

// Optimal-string-alignment Damerau-Levenshtein: a transposition ("sheer"/"shear") costs 1.
size_t edit_distance(const std::string& a, const std::string& b) {
  const size_t n = a.size(), m = b.size();
  std::vector<std::vector<size_t>> d(n + 1, std::vector<size_t>(m + 1));
  for (size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (size_t i = 1; i <= n; ++i)
    for (size_t j = 1; j <= m; ++j) {
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1,
                          d[i - 1][j - 1] + (a[i - 1] != b[j - 1] ? 1 : 0)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

// Nearest candidate, only if close enough that the suggestion is likely what was meant.
std::optional<std::string> nearest(const std::string& word, const std::vector<std::string>& cands) {
  std::optional<std::string> best;
  size_t best_d = std::max<size_t>(2, word.size() / 3) + 1;
  for (const auto& c : cands) {
    const size_t d = edit_distance(word, c);
    if (d < best_d) best_d = d, best = c;
  }
  return best;
}

std::string qualified(const TableState& s, const std::string& key) {
  return s.path.empty() ? key : s.path + "." + key;
}
std::string table_label(const TableState& s) {  // "in [material]" / "at the top level"
  return s.path.empty() ? "at the top level" : "in [" + s.path + "]";
}

// Looks the key up and records it as asked: the query itself is the schema.
toml::node* lookup(TableState& s, const std::string& key) {
  if (std::find(s.asked.begin(), s.asked.end(), key) == s.asked.end()) s.asked.push_back(key);
  return s.tbl->get(key);
}

std::string key_loc(const TableState& s, const std::string& key) {
  auto it = s.tbl->find(key);
  if (it == s.tbl->end()) return s.loc;
  return format_loc(it->first.source(), s.doc->filename);
}

// Prefer the value's own position (exact for array elements); fall back to its key's.
std::string node_loc(const TableState& s, const std::string& key, const toml::node& n) {
  const auto& r = n.source();
  if (r.begin.line == 0 && !(r.path && is_set_origin(*r.path))) return key_loc(s, key);
  return format_loc(r, s.doc->filename);
}

[[noreturn]] void missing(const TableState& s, const std::string& key, const std::string& expected) {
  // A present key that is a near miss of the missing one is most likely its misspelling.
  std::string hint;
  for (const auto& [k, v] : *s.tbl) {
    const std::string present(k.str());
    if (nearest(present, {key}))
      hint += "; found '" + present + "' at " + format_loc(k.source(), s.doc->filename) +
              ": did you mean '" + key + "'?";
  }
  fail(s.loc + ": missing required key '" + key + "' " + table_label(s) + " (expected " +
       expected + ")" + hint);
}

[[noreturn]] void wrong_type(const std::string& loc, const std::string& label,
                             const toml::node& n, const std::string& expected) {
  fail(loc + ": " + label + ": expected " + expected + ", got " + type_name(n) + " " + show(n));
}

std::string real_expectation(const std::string& what, const std::string& key, RealRange r,
                             const std::string& units) {
  const bool bounded = std::isfinite(r.min) || std::isfinite(r.max);
  return what + (bounded ? ", allowed " + r.describe(key) : "") + units_suffix(units);
}

double to_real(const TableState& s, const std::string& key, const std::string& label,
               const toml::node& n, RealRange r, const std::string& units,
               const std::string& expected = "real") {
  const std::string loc = node_loc(s, key, n);
  double x = 0;
  if (auto i = n.as_integer()) x = static_cast<double>(i->get());
  else if (auto f = n.as_floating_point()) x = f->get();
  else wrong_type(loc, label, n, expected);
  if (!std::isfinite(x)) fail(loc + ": " + label + " = " + fmt_real(x) + " is not a finite number");
  if (!r.contains(x))
    fail(loc + ": " + label + " = " + fmt_real(x) + " is out of range; allowed " +
         r.describe(key) + units_suffix(units));
  return x;
}

int64_t to_integer(const TableState& s, const std::string& key, const std::string& label,
                   const toml::node& n, IntRange r) {
  const std::string loc = node_loc(s, key, n);
  int64_t v = 0;
  if (auto i = n.as_integer()) {
    v = i->get();
  } else if (auto f = n.as_floating_point()) {
    // Accept 2e4 for 20000 (people write counts that way), but never silently truncate.
    const double d = f->get();
    if (!std::isfinite(d)) fail(loc + ": " + label + " = " + fmt_real(d) + " is not a finite number");
    if (d != std::trunc(d) || std::fabs(d) >= 9.2e18) wrong_type(loc, label, n, "integer");
    v = static_cast<int64_t>(d);
  } else {
    wrong_type(loc, label, n, "integer");
  }
  if (!r.contains(v))
    fail(loc + ": " + label + " = " + std::to_string(v) + " is out of range; allowed " +
         r.describe(key));
  return v;
}

std::shared_ptr<TableState> child(TableState& parent, const std::string& id, toml::table* t,
                                  std::string path, std::string loc) {
  auto& c = parent.children[id];
  if (!c || c->tbl != t) {
    c = std::make_shared<TableState>();
    c->doc = parent.doc;
    c->tbl = t;
    c->path = std::move(path);
    c->loc = std::move(loc);
  }
  return c;
}

const toml::array* array_of_tables(TableState& s, const std::string& key) {
  const toml::node* n = lookup(s, key);
  if (!n) return nullptr;
  const toml::array* a = n->as_array();
  if (!a || (!a->empty() && !a->is_array_of_tables()))
    wrong_type(key_loc(s, key), qualified(s, key), *n, "array of tables ([[" + key + "]])");
  return a;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

bool is_index(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}
}  // namespace

// ---------------------------------------------------------------------------------------------
std::string RealRange::describe(const std::string& name) const {
  if (!std::isfinite(min) && !std::isfinite(max)) return "any finite " + name;
  std::string s;
  if (std::isfinite(min)) s += fmt_real(min) + (min_inclusive ? " <= " : " < ");
  s += name;
  if (std::isfinite(max)) s += (max_inclusive ? " <= " : " < ") + fmt_real(max);
  return s;
}

std::string IntRange::describe(const std::string& name) const {
  const bool lo = min != std::numeric_limits<int64_t>::min();
  const bool hi = max != std::numeric_limits<int64_t>::max();
  if (!lo && !hi) return "any integer " + name;
  return (lo ? std::to_string(min) + " <= " : "") + name + (hi ? " <= " + std::to_string(max) : "");
}

// ---------------------------------------------------------------------------------------------
InputDocument InputDocument::parse_string(const std::string& text, const std::string& name) {
  auto doc = std::make_shared<detail::DocumentData>();
  doc->filename = name;
  try {
    doc->root = toml::parse(std::string_view(text), std::string_view(name));
  } catch (const toml::parse_error& e) {
    fail(format_loc(e.source(), name) + ": TOML syntax error: " + std::string(e.description()));
  }
  InputDocument d;
  d.root_ = std::make_shared<TableState>();
  d.root_->doc = doc;
  d.root_->tbl = &doc->root;
  d.root_->loc = name;
  return d;
}

InputDocument InputDocument::parse_file(const std::string& path) {
  // Read it ourselves so a missing file gets our message rather than toml++'s.
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("cannot open input file '" + path + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_string(ss.str(), path);
}

TableReader InputDocument::root() { return TableReader(root_); }
const std::string& InputDocument::filename() const { return root_->doc->filename; }

void InputDocument::apply_override(const std::string& assignment) {
  const std::string origin = "--set " + assignment;
  const auto eq = assignment.find('=');
  if (eq == std::string::npos) fail(origin + ": expected key=value");
  std::vector<std::string> parts;
  std::stringstream keys(assignment.substr(0, eq));
  for (std::string p; std::getline(keys, p, '.');) parts.push_back(trim(p));
  if (parts.empty() || std::any_of(parts.begin(), parts.end(), [](auto& p) { return p.empty(); }))
    fail(origin + ": malformed key '" + trim(assignment.substr(0, eq)) + "'");

  // A TOML value if it parses as exactly one ("0.3", "true", "[1, 2]", "\"x\""), else a bare
  // string so that --set contact.model=hertz works without shell-quoting the quotes.
  const std::string text = trim(assignment.substr(eq + 1));
  toml::table parsed;
  toml::node* value = nullptr;
  try {
    parsed = toml::parse(std::string_view("v = " + text), std::string_view(origin));
    if (parsed.size() == 1) value = parsed.get("v");
  } catch (const toml::parse_error&) {
  }
  toml::value<std::string> bare(text);
  if (!value) value = &bare;

  toml::source_region src;  // keys created here report the --set origin
  src.path = std::make_shared<const std::string>(origin);
  toml::table* t = &root_->doc->root;
  for (size_t i = 0; i < parts.size(); ++i) {
    const std::string& name = parts[i];
    if (is_index(name)) fail(origin + ": index " + name + " must follow the name of an array of tables");
    if (i + 1 == parts.size()) {
      t->erase(name);  // erase first: assigning in place would keep the old key's file position
      value->visit([&](auto& v) { t->insert(toml::key(name, src), std::move(v)); });
      return;
    }
    toml::node* n = t->get(name);
    if (is_index(parts[i + 1])) {
      toml::array* a = n ? n->as_array() : nullptr;
      if (!a || (!a->empty() && !a->is_array_of_tables()))
        fail(origin + ": '" + name + "' is not an array of tables ([[" + name + "]])");
      const std::string& ix = parts[i + 1];
      const size_t k = ix.size() > 9 ? 0 : std::stoul(ix);
      if (k < 1 || k > a->size())
        fail(origin + ": index " + ix + " is out of range; the input has " +
             std::to_string(a->size()) + " [[" + name + "]] table(s), numbered from 1");
      if (i + 2 == parts.size()) fail(origin + ": expected a key after the index " + ix);
      t = a->get(k - 1)->as_table();
      ++i;
      continue;
    }
    if (!n) n = &t->insert(toml::key(name, src), toml::table{}).first->second;
    if (!n->is_table()) fail(origin + ": '" + name + "' is not a table (it holds " + type_name(*n) + " " + show(*n) + ")");
    t = n->as_table();
  }
}

// ---------------------------------------------------------------------------------------------
bool TableReader::has(const std::string& key) const { return s_->tbl->contains(key); }
const std::string& TableReader::path() const { return s_->path; }
std::string TableReader::where(const std::string& key) const { return key_loc(*s_, key); }

std::optional<TableReader> TableReader::optional_table(const std::string& key) {
  toml::node* n = lookup(*s_, key);
  if (!n) return std::nullopt;
  if (!n->is_table()) wrong_type(key_loc(*s_, key), qualified(*s_, key), *n, "table");
  return TableReader(child(*s_, key, n->as_table(), qualified(*s_, key), node_loc(*s_, key, *n)));
}

TableReader TableReader::table(const std::string& key) {
  if (auto t = optional_table(key)) return *t;
  missing(*s_, key, "table [" + qualified(*s_, key) + "]");
}

size_t TableReader::array_size(const std::string& key) {
  const toml::array* a = array_of_tables(*s_, key);
  return a ? a->size() : 0;
}

TableReader TableReader::array_table(const std::string& key, size_t index0) {
  toml::array* a = const_cast<toml::array*>(array_of_tables(*s_, key));
  if (!a) missing(*s_, key, "array of tables ([[" + key + "]])");
  const std::string path = qualified(*s_, key) + "[" + std::to_string(index0 + 1) + "]";
  if (index0 >= a->size())
    fail(key_loc(*s_, key) + ": " + path + " requested but there are only " +
         std::to_string(a->size()) + " [[" + key + "]] tables");
  toml::node* n = a->get(index0);
  return TableReader(child(*s_, path, n->as_table(), path, node_loc(*s_, key, *n)));
}

double TableReader::real(const std::string& key, RealRange r, const std::string& units) {
  const toml::node* n = lookup(*s_, key);
  if (!n) missing(*s_, key, real_expectation("real", key, r, units));
  return to_real(*s_, key, qualified(*s_, key), *n, r, units);
}

double TableReader::real(const std::string& key, RealRange r, double default_value,
                         const std::string& units) {
  const toml::node* n = lookup(*s_, key);
  return n ? to_real(*s_, key, qualified(*s_, key), *n, r, units) : default_value;
}

std::optional<double> TableReader::real_or_auto(const std::string& key, RealRange r,
                                                const std::string& units) {
  const toml::node* n = lookup(*s_, key);
  if (!n) return std::nullopt;
  if (auto str = n->as_string(); str && str->get() == "auto") return std::nullopt;
  return to_real(*s_, key, qualified(*s_, key), *n, r, units, "real or \"auto\"");
}

int64_t TableReader::integer(const std::string& key, IntRange r) {
  const toml::node* n = lookup(*s_, key);
  if (!n) {
    const bool bounded = r.min != IntRange{}.min || r.max != IntRange{}.max;
    missing(*s_, key, "integer" + (bounded ? ", allowed " + r.describe(key) : std::string()));
  }
  return to_integer(*s_, key, qualified(*s_, key), *n, r);
}

int64_t TableReader::integer(const std::string& key, IntRange r, int64_t default_value) {
  const toml::node* n = lookup(*s_, key);
  return n ? to_integer(*s_, key, qualified(*s_, key), *n, r) : default_value;
}

std::string TableReader::choice(const std::string& key, const std::vector<std::string>& allowed) {
  const toml::node* n = lookup(*s_, key);
  const std::string expected = "one of " + quoted_list(allowed, "\"");
  if (!n) missing(*s_, key, expected);
  const std::string loc = node_loc(*s_, key, *n);
  if (!n->is_string()) wrong_type(loc, qualified(*s_, key), *n, expected);
  const std::string v = n->as_string()->get();
  if (std::find(allowed.begin(), allowed.end(), v) != allowed.end()) return v;
  const auto near = nearest(v, allowed);
  fail(loc + ": " + qualified(*s_, key) + " = \"" + v + "\" is not " + expected +
       (near ? "; did you mean \"" + *near + "\"?" : ""));
}

std::string TableReader::choice(const std::string& key, const std::vector<std::string>& allowed,
                                const std::string& default_value) {
  if (std::find(allowed.begin(), allowed.end(), default_value) == allowed.end())
    throw std::logic_error("choice default '" + default_value + "' is not an allowed value");
  return has(key) ? choice(key, allowed) : (lookup(*s_, key), default_value);
}

std::string TableReader::string(const std::string& key) {
  const toml::node* n = lookup(*s_, key);
  if (!n) missing(*s_, key, "string");
  if (!n->is_string()) wrong_type(node_loc(*s_, key, *n), qualified(*s_, key), *n, "string");
  return n->as_string()->get();
}

std::string TableReader::string(const std::string& key, const std::string& default_value) {
  return has(key) ? string(key) : (lookup(*s_, key), default_value);
}

bool TableReader::boolean(const std::string& key) {
  const toml::node* n = lookup(*s_, key);
  if (!n) missing(*s_, key, "boolean");
  if (!n->is_boolean()) wrong_type(node_loc(*s_, key, *n), qualified(*s_, key), *n, "boolean");
  return n->as_boolean()->get();
}

bool TableReader::boolean(const std::string& key, bool default_value) {
  return has(key) ? boolean(key) : (lookup(*s_, key), default_value);
}

std::array<double, 3> TableReader::vec3(const std::string& key, RealRange each,
                                        std::array<double, 3> default_value,
                                        const std::string& units) {
  const toml::node* n = lookup(*s_, key);
  if (!n) return default_value;
  const toml::array* a = n->as_array();
  if (!a || a->size() != 3)
    wrong_type(node_loc(*s_, key, *n), qualified(*s_, key), *n, "array of 3 reals");
  std::array<double, 3> v{};
  // Named by axis: "run.gravity (x)", not by a list index.
  for (size_t i = 0; i < 3; ++i)
    v[i] = to_real(*s_, key, qualified(*s_, key) + " (" + "xyz"[i] + ")", *a->get(i), each, units);
  return v;
}

std::vector<double> TableReader::real_list(const std::string& key, RealRange each,
                                           const std::string& units) {
  const std::string expected = "non-empty array of reals";
  const toml::node* n = lookup(*s_, key);
  if (!n) missing(*s_, key, real_expectation(expected, key, each, units));
  const toml::array* a = n->as_array();
  if (!a || a->empty()) wrong_type(node_loc(*s_, key, *n), qualified(*s_, key), *n, expected);
  std::vector<double> v;
  for (size_t i = 0; i < a->size(); ++i)
    v.push_back(to_real(*s_, key, qualified(*s_, key) + "[" + std::to_string(i + 1) + "]",
                        *a->get(i), each, units));
  return v;
}

std::vector<int64_t> TableReader::integer_list(const std::string& key, IntRange each) {
  const std::string expected = "non-empty array of integers";
  const toml::node* n = lookup(*s_, key);
  if (!n) missing(*s_, key, expected);
  const toml::array* a = n->as_array();
  if (!a || a->empty()) wrong_type(node_loc(*s_, key, *n), qualified(*s_, key), *n, expected);
  std::vector<int64_t> v;
  for (size_t i = 0; i < a->size(); ++i)
    v.push_back(to_integer(*s_, key, qualified(*s_, key) + "[" + std::to_string(i + 1) + "]",
                           *a->get(i), each));
  return v;
}

std::vector<std::string> TableReader::choice_list(const std::string& key, const std::vector<std::string>& allowed) {
  const std::string expected = "non-empty array of " + quoted_list(allowed, "\"");
  const toml::node* n = lookup(*s_, key);
  if (!n) missing(*s_, key, expected);
  const toml::array* a = n->as_array();
  if (!a || a->empty()) wrong_type(node_loc(*s_, key, *n), qualified(*s_, key), *n, expected);
  std::vector<std::string> v;
  for (size_t i = 0; i < a->size(); ++i) {
    const toml::node& e = *a->get(i);
    const std::string label = qualified(*s_, key) + "[" + std::to_string(i + 1) + "]";
    const std::string loc = node_loc(*s_, key, e);
    if (!e.is_string()) wrong_type(loc, label, e, "string");
    const std::string x = e.as_string()->get();
    if (std::find(allowed.begin(), allowed.end(), x) == allowed.end()) {
      const auto near = nearest(x, allowed);
      fail(loc + ": " + label + " = \"" + x + "\" is not one of " + quoted_list(allowed, "\"") +
           (near ? "; did you mean \"" + *near + "\"?" : ""));
    }
    v.push_back(x);
  }
  return v;
}

void TableReader::declare(const std::string& key) { lookup(*s_, key); }

std::optional<double> TableReader::optional_real(const std::string& key, RealRange r, const std::string& units) {
  if (!has(key)) {
    lookup(*s_, key);
    return std::nullopt;
  }
  return real(key, r, units);
}

void TableReader::finish() {
  // All unknown keys at once, in file order, so one run shows every typo.
  std::vector<std::tuple<uint32_t, uint32_t, std::string>> errs;
  for (auto&& kv : *s_->tbl) {
    const toml::key& k = kv.first;
    const std::string key(k.str());
    if (std::find(s_->asked.begin(), s_->asked.end(), key) != s_->asked.end()) continue;
    std::string msg = key_loc(*s_, key) + ": unknown key '" + key + "' " + table_label(*s_);
    if (auto near = nearest(key, s_->asked)) msg += "; did you mean '" + *near + "'?";
    else if (s_->asked.empty()) msg += "; no keys are allowed there";
    else msg += "; valid keys are " + quoted_list(s_->asked, "'");
    errs.emplace_back(k.source().begin.line, k.source().begin.column, msg);
  }
  if (errs.empty()) return;
  std::sort(errs.begin(), errs.end());
  std::string all;
  for (const auto& e : errs) all += (all.empty() ? "" : "\n") + std::get<2>(e);
  fail(all);
}

}  // namespace polydem::app
