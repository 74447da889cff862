#include "io/lammps_data.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "io/atomic_file.hpp"

namespace polydem::app {

namespace {

constexpr double pi = 3.14159265358979323846;

std::string strip_comment(const std::string& line) {
  const auto hash = line.find('#');
  std::string s = hash == std::string::npos ? line : line.substr(0, hash);
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

[[noreturn]] void fail(const std::string& path, int line, const std::string& what) {
  throw std::runtime_error(path + ":" + std::to_string(line) + ": LAMMPS data file: " + what);
}

//! The words of `ls` not read yet ("" when none): anything after the fields of a line is an error.
std::string rest_of(std::istringstream& ls) {
  std::string rest, word;
  while (ls >> word) rest += (rest.empty() ? "" : " ") + word;
  return rest;
}

//! Whether `word` is a whole integer (an image flag): optional sign, digits only.
bool is_integer(const std::string& word, int& value) {
  std::size_t used = 0;
  try {
    const long v = std::stol(word, &used);
    if (used != word.size() || v < -1000000000L || v > 1000000000L) return false;
    value = static_cast<int>(v);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

LammpsData read_lammps_data(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw std::runtime_error("LAMMPS data file '" + path + "' is a directory, not a file");
  errno = 0;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open LAMMPS data file '" + path + "': " + os_reason(errno));
  LammpsData data;
  long long natoms = -1;
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  bool have_box[3] = {false, false, false};
  std::string raw;
  int line_no = 1;
  std::getline(in, raw);  // the first line is the title, always skipped
  std::map<GlobalId, std::size_t> index_of;
  std::string section;
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string line = strip_comment(raw);
    if (line.empty()) continue;
    std::istringstream ls(line);
    if (line == "Atoms" || line == "Velocities" || line == "Masses" || line == "Bonds" ||
        line.rfind("Atoms", 0) == 0 || line.rfind("Velocities", 0) == 0) {
      section = line.substr(0, line.find_first_of(" \t") == std::string::npos ? line.size() : line.find_first_of(" \t"));
      if (section == "Atoms" && raw.find('#') != std::string::npos &&
          raw.find("sphere") == std::string::npos)
        fail(path, line_no, "Atoms section is not atom_style sphere (" + raw + ")");
      if (section != "Atoms" && section != "Velocities" && section != "Masses")
        fail(path, line_no, "unsupported section '" + section + "'");
      if (section == "Atoms") {
        if (natoms < 0) fail(path, line_no, "Atoms before the 'atoms' header line");
        data.particles.id.reserve(static_cast<std::size_t>(natoms));
      }
      continue;
    }
    if (section.empty()) {  // header
      if (line.find("xlo xhi") != std::string::npos || line.find("ylo yhi") != std::string::npos ||
          line.find("zlo zhi") != std::string::npos) {
        const int d = line.find("xlo") != std::string::npos ? 0 : line.find("ylo") != std::string::npos ? 1 : 2;
        if (!(ls >> lo[d] >> hi[d]) || !(hi[d] > lo[d])) fail(path, line_no, "bad box bounds");
        have_box[d] = true;
      } else if (line.find("xy xz yz") != std::string::npos) {
        double xy, xz, yz;
        ls >> xy >> xz >> yz;
        if (xy != 0.0 || xz != 0.0 || yz != 0.0) fail(path, line_no, "triclinic boxes are not supported");
      } else if (line.find(" atoms") != std::string::npos) {
        if (!(ls >> natoms) || natoms < 0) fail(path, line_no, "bad atom count");
      } else if (line.find("atom types") != std::string::npos) {
        // types carry no physics here: material is global
      } else {
        fail(path, line_no, "unsupported header line '" + line + "'");
      }
      continue;
    }
    if (section == "Masses") continue;
    if (section == "Atoms") {
      long long id;
      int type;
      double diameter, density;
      Vec3 x;
      if (!(ls >> id >> type >> diameter >> density >> x[0] >> x[1] >> x[2]))
        fail(path, line_no, "expected 'id type diameter density x y z [ix iy iz]'");
      if (id <= 0) fail(path, line_no, "atom id " + std::to_string(id) + ": ids must be positive");
      // Optional image flags: none or three integers, nothing after them.
      int image[3] = {0, 0, 0};
      std::vector<std::string> extra;
      for (std::string word; ls >> word;) extra.push_back(word);
      if (!extra.empty()) {
        if (extra.size() < 3 || !is_integer(extra[0], image[0]) || !is_integer(extra[1], image[1]) ||
            !is_integer(extra[2], image[2])) {
          std::string got;
          for (const std::string& w : extra) got += (got.empty() ? "" : " ") + w;
          fail(path, line_no, "after 'id type diameter density x y z' only three integer image flags may follow, got '" +
                                  got + "'");
        }
        if (extra.size() > 3)
          fail(path, line_no, "unexpected text after the image flags: '" + extra[3] + "'");
      }
      if (!(diameter > 0.0) || !(density > 0.0))
        fail(path, line_no, "diameter and density must be positive (point particles are not supported)");
      if (index_of.count(id)) fail(path, line_no, "duplicate atom id " + std::to_string(id));
      index_of[id] = data.particles.size();
      for (int d = 0; d < 3; ++d) x[d] += image[d] * (hi[d] - lo[d]);
      data.particles.add_sphere(id, x, 0.5 * diameter, density);
      data.type.push_back(type);
    } else if (section == "Velocities") {
      long long id;
      double v[6];
      if (!(ls >> id >> v[0] >> v[1] >> v[2] >> v[3] >> v[4] >> v[5]))
        fail(path, line_no, "expected 'id vx vy vz wx wy wz'");
      const std::string rest = rest_of(ls);
      if (!rest.empty()) fail(path, line_no, "unexpected text after 'id vx vy vz wx wy wz': '" + rest + "'");
      auto it = index_of.find(id);
      if (it == index_of.end()) fail(path, line_no, "velocity for unknown atom id " + std::to_string(id));
      for (int d = 0; d < 3; ++d) {
        data.particles.velocity[it->second][d] = v[d];
        data.particles.angular_velocity[it->second][d] = v[3 + d];
      }
    }
  }
  for (int d = 0; d < 3; ++d)
    if (!have_box[d]) fail(path, line_no, "missing box bounds for dimension " + std::to_string(d));
  if (static_cast<long long>(data.particles.size()) != natoms)
    fail(path, line_no, "header says " + std::to_string(natoms) + " atoms, Atoms section has " +
                            std::to_string(data.particles.size()));
  for (int d = 0; d < 3; ++d) {
    data.box.lo[d] = lo[d];
    data.box.length[d] = hi[d] - lo[d];
  }
  for (auto& x : data.particles.position) x = data.box.wrap(x);
  return data;
}

void write_lammps_data(const std::string& path, const PeriodicBox& box, const HostParticles& p,
                       const std::string& title) {
  AtomicFile file(path);
  std::ostream& out = file.stream();
  out << std::setprecision(17);
  out << title << "\n\n" << p.size() << " atoms\n1 atom types\n\n";
  const char* names[3] = {"x", "y", "z"};
  for (int d = 0; d < 3; ++d)
    out << box.lo[d] << " " << box.hi(d) << " " << names[d] << "lo " << names[d] << "hi\n";
  out << "\nAtoms # sphere\n\n";
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double r = p.radius[i];
    const double density = p.mass[i] / (4.0 / 3.0 * pi * r * r * r);
    out << p.id[i] << " 1 " << 2.0 * r << " " << density << " " << p.position[i][0] << " "
        << p.position[i][1] << " " << p.position[i][2] << " 0 0 0\n";
  }
  out << "\nVelocities\n\n";
  for (std::size_t i = 0; i < p.size(); ++i) {
    out << p.id[i];
    for (int d = 0; d < 3; ++d) out << " " << p.velocity[i][d];
    for (int d = 0; d < 3; ++d) out << " " << p.angular_velocity[i][d];
    out << "\n";
  }
  file.commit();
}

}  // namespace polydem::app
