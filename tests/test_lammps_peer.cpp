// The contact law and integrator against the reference peer, LAMMPS (Debian's `lammps`, 29 Sep 2021,
// `pair_style granular` hertz/material + mindlin + tsuji + limit_damping, `fix nve/sphere`), on a
// small dense polydisperse periodic packing. Both codes start from the same LAMMPS data file; forces
// and torques at step 0 and the trajectory over 100 steps are compared particle by particle.
// The parameter mapping and the measured agreement are in tests/lammps/NOTES.md.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "io/lammps_data.hpp"
#include "protocol/sample.hpp"
#include "contact_test_rig.hpp"
#include "physics/restitution.hpp"

using namespace polydem;
using namespace polydem::app;
using namespace polydem::testing;

namespace {

// ---- Every parameter of the comparison, for both codes ----------------------------------------
constexpr double density = 2650.0;                   // kg/m^3
const physics::ElasticMaterial material{29e9, 0.2};  // G, ν (the paper's material)
constexpr double restitution = 0.5;                  // e asked of polydem
constexpr double friction = 0.3;                     // μ
constexpr double tangential_damping = 0.5;           // x_γt
constexpr int particle_count = 300;
constexpr double size_ratio = 5.0;  // d_max / d_min, "linear" PSD
constexpr double d_max = 1e-3;
constexpr double cloud_fraction = 0.30;   // of the non-touching random cloud
constexpr double packed_fraction = 0.64;  // after the affine shrink
constexpr double overlap_limit = 4e-3;    // δ / min(r_i, r_j) left by the relaxation
constexpr double speed = 0.25;            // velocity components uniform in ±speed (m/s)
constexpr int steps = 100;
constexpr int dump_every = 10;
constexpr double list_skin_fraction = 0.1;  // Verlet skin (both codes), fraction of d_min

//! Deterministic uniform numbers in [0, 1) (53 bits of mt19937_64, independent of the library's
//! distribution implementations).
struct Uniform {
  std::mt19937_64 rng;
  explicit Uniform(std::uint64_t seed) : rng(seed) {}
  double operator()() { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
};

struct Packing {
  PeriodicBox box;
  HostParticles particles;
  double d_min = 0.0;
};

//! A random cloud squeezed affinely to a dense solid fraction, then relaxed (host Jacobi sweeps
//! that push overlapping pairs apart, mass-weighted) until no overlap exceeds overlap_limit of the
//! smaller radius; then random velocities and spins. Fully deterministic (single thread, fixed order).
Packing make_packing() {
  SampleConfig cfg;
  cfg.psd = "linear";
  cfg.size_ratio = size_ratio;
  cfg.d_max = d_max;
  cfg.particles = particle_count;
  cfg.seed = 20260113;
  cfg.solid_fraction = cloud_fraction;
  GeneratedSample sample = generate_random_cloud(cfg, density);
  compress_affinely(sample, cloud_fraction, packed_fraction);
  Packing p;
  p.box = sample.box;
  p.particles = sample.particles;
  HostParticles& h = p.particles;
  const int n = static_cast<int>(h.size());


  const double d_min = *std::min_element(h.radius.begin(), h.radius.end()) * 2.0;
  p.d_min = d_min;
  std::vector<Vec3> shift(n);
  for (int sweep = 0; sweep < 5000; ++sweep) {
    std::fill(shift.begin(), shift.end(), Vec3{{0.0, 0.0, 0.0}});
    double worst = 0.0;
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) {
        const Vec3 branch = p.box.minimum_image(h.position[i] - h.position[j]);
        const double radius_sum = h.radius[i] + h.radius[j];
        if (norm2(branch) >= radius_sum * radius_sum) continue;
        const double r = std::sqrt(norm2(branch));
        const double r_small = std::min(h.radius[i], h.radius[j]);
        const double overlap = h.radius[i] + h.radius[j] - r;
        worst = std::max(worst, overlap / r_small);
        // Aim just below the limit; a pair already below it is left alone (it stays a contact).
        const double excess = overlap - 0.5 * overlap_limit * r_small;
        if (excess <= 0.0) continue;
        const double wi = h.mass[j] / (h.mass[i] + h.mass[j]), wj = h.mass[i] / (h.mass[i] + h.mass[j]);
        const Vec3 u = (1.0 / r) * branch;
        shift[i] = shift[i] + (0.5 * excess * wi) * u;
        shift[j] = shift[j] - (0.5 * excess * wj) * u;
      }
    if (worst <= overlap_limit) break;
    for (int i = 0; i < n; ++i) h.position[i] = p.box.wrap(h.position[i] + shift[i]);
  }

  Uniform uniform(0x5eed);
  for (int i = 0; i < n; ++i) {
    for (int d = 0; d < 3; ++d) h.velocity[i][d] = speed * (2.0 * uniform() - 1.0);
    for (int d = 0; d < 3; ++d) h.angular_velocity[i][d] = speed / h.radius[i] * (2.0 * uniform() - 1.0);
  }
  return p;
}

//! Host brute force through the minimum image: pairs (i < j) closer than r_i + r_j + skin.
std::vector<std::pair<int, int>> pairs_within(const PeriodicBox& box, const HostParticles& h, double skin) {
  std::vector<std::pair<int, int>> out;
  const int n = static_cast<int>(h.size());
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const double reach = h.radius[i] + h.radius[j] + skin;
      if (norm2(box.minimum_image(h.position[i] - h.position[j])) < reach * reach) out.emplace_back(i, j);
    }
  return out;
}

//! One snapshot of a LAMMPS `dump custom`, indexed by atom id − 1.
struct Frame {
  std::int64_t step = -1;
  std::vector<double> radius, mass;
  std::vector<Vec3> x, v, omega, f, torque;
};

std::vector<Frame> read_dump(const std::string& path) {
  std::ifstream in(path);
  std::vector<Frame> frames;
  std::string line;
  while (std::getline(in, line)) {
    if (line != "ITEM: TIMESTEP") continue;
    Frame fr;
    std::getline(in, line);
    fr.step = std::stoll(line);
    std::getline(in, line);  // ITEM: NUMBER OF ATOMS
    std::getline(in, line);
    const int n = std::stoi(line);
    for (int k = 0; k < 4; ++k) std::getline(in, line);  // box bounds
    std::getline(in, line);                              // ITEM: ATOMS id ...
    std::istringstream header(line.substr(std::string("ITEM: ATOMS").size()));
    std::vector<std::string> columns;
    for (std::string c; header >> c;) columns.push_back(c);
    fr.radius.resize(n);
    fr.mass.resize(n);
    fr.x.resize(n);
    fr.v.resize(n);
    fr.omega.resize(n);
    fr.f.resize(n);
    fr.torque.resize(n);
    std::map<std::string, std::pair<std::vector<Vec3>*, int>> vec = {
        {"x", {&fr.x, 0}},          {"y", {&fr.x, 1}},          {"z", {&fr.x, 2}},
        {"vx", {&fr.v, 0}},         {"vy", {&fr.v, 1}},         {"vz", {&fr.v, 2}},
        {"omegax", {&fr.omega, 0}}, {"omegay", {&fr.omega, 1}}, {"omegaz", {&fr.omega, 2}},
        {"fx", {&fr.f, 0}},         {"fy", {&fr.f, 1}},         {"fz", {&fr.f, 2}},
        {"tqx", {&fr.torque, 0}},   {"tqy", {&fr.torque, 1}},   {"tqz", {&fr.torque, 2}}};
    for (int a = 0; a < n; ++a) {
      std::getline(in, line);
      std::istringstream row(line);
      std::vector<double> values(columns.size());
      for (auto& value : values) row >> value;
      const int index = static_cast<int>(values[0]) - 1;  // column 0 is id
      for (std::size_t c = 1; c < columns.size(); ++c) {
        if (columns[c] == "radius")
          fr.radius[index] = values[c];
        else if (columns[c] == "mass")
          fr.mass[index] = values[c];
        else
          (*vec.at(columns[c]).first)[index][vec.at(columns[c]).second] = values[c];
      }
    }
    frames.push_back(std::move(fr));
  }
  return frames;
}

//! max over particles of |a − b| / max(|b|, floor), floor = floor_fraction × RMS |b| (b: LAMMPS).
double relative_error(const std::vector<Vec3>& a, const std::vector<Vec3>& b, double floor_fraction) {
  double rms = 0.0;
  for (const auto& y : b) rms += norm2(y);
  rms = std::sqrt(rms / static_cast<double>(b.size()));
  const double floor = floor_fraction * rms;
  double worst = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    worst = std::max(worst, std::sqrt(norm2(a[i] - b[i])) / std::max(std::sqrt(norm2(b[i])), floor));
  return worst;
}

//! Counts, before each force pass, what the contacts are doing (by evaluating the same contact law on
//! the host on copies, so the run itself is untouched): contacts, sliding contacts, contacts whose
//! normal force is clamped at zero (limit_damping), and which pairs touched at all.
class ContactCensus : public StepModule {
 public:
  explicit ContactCensus(const FixedListContacts& contacts) : contacts_(contacts) {}
  std::string name() const override { return "contact_census"; }
  void compute_forces(SimulationState& s, ForcePass pass) override {
    const HostParticles h = s.particles.copy_to_host();
    const auto& list = contacts_.forces.list();
    auto offsets = Kokkos::create_mirror_view_and_copy(HostSpace(), list.offsets);
    auto neighbors = Kokkos::create_mirror_view_and_copy(HostSpace(), list.neighbors);
    auto history = Kokkos::create_mirror_view_and_copy(HostSpace(), contacts_.forces.tangential_history());
    std::set<std::pair<int, int>> now;
    for (int i = 0; i < list.count; ++i)
      for (int slot = offsets(i); slot < offsets(i + 1); ++slot) {
        const int j = neighbors(slot);
        const Vec3 branch = s.box.minimum_image(h.position[i] - h.position[j]);
        const double radius_sum = h.radius[i] + h.radius[j];
        if (norm2(branch) >= radius_sum * radius_sum) continue;
        physics::ContactKinematics c;
        c.distance = std::sqrt(norm2(branch));
        c.normal = (1.0 / c.distance) * branch;
        c.overlap = radius_sum - c.distance;
        c.radius_i = h.radius[i];
        c.radius_j = h.radius[j];
        c.effective_radius = c.radius_i * c.radius_j / radius_sum;
        c.effective_mass = h.mass[i] * h.mass[j] / (h.mass[i] + h.mass[j]);
        c.relative_velocity = h.velocity[i] - h.velocity[j];
        c.angular_velocity_i = h.angular_velocity[i];
        c.angular_velocity_j = h.angular_velocity[j];
        Vec3 displacement{{history(slot, 0), history(slot, 1), history(slot, 2)}};
        const auto r = physics::hertz_mindlin(contacts_.forces.params(), c, displacement, s.timestep,
                                              pass == ForcePass::step);
        now.insert({i, j});
        touched.insert({i, j});
        // A clamped contact (F_n = 0, hence μF_n = 0) has no force at all; sliding counts the others.
        if (norm2(r.force_on_i) == 0.0)
          clamped_pairs.insert({i, j}), ++clamped_contact_steps;
        else if (r.sliding)
          sliding_pairs.insert({i, j}), ++sliding_contact_steps;
      }
    if (contacts_per_pass.empty()) initial = now;
    for (const auto& pair : initial)
      if (!now.count(pair)) opened.insert(pair);
    contacts_per_pass.push_back(static_cast<int>(now.size()));
  }
  std::vector<int> contacts_per_pass;
  //! Contacts at step 0, pairs in contact at any pass, initial contacts that opened, and so on.
  std::set<std::pair<int, int>> initial, touched, opened, sliding_pairs, clamped_pairs;
  long sliding_contact_steps = 0, clamped_contact_steps = 0;

 private:
  const FixedListContacts& contacts_;
};

//! Particles with a contact (δ > 0) whose minimum image is not the plain difference of positions.
std::vector<bool> has_image_contact(const PeriodicBox& box, const HostParticles& h,
                                    const std::vector<std::pair<int, int>>& pairs) {
  std::vector<bool> out(h.size(), false);
  for (auto [i, j] : pairs) {
    const Vec3 raw = h.position[i] - h.position[j];
    const Vec3 branch = box.minimum_image(raw);
    const double radius_sum = h.radius[i] + h.radius[j];
    if (norm2(branch) < radius_sum * radius_sum &&
        (raw[0] != branch[0] || raw[1] != branch[1] || raw[2] != branch[2]))
      out[i] = out[j] = true;
  }
  return out;
}

std::string number(double x) {
  std::ostringstream s;
  s << std::setprecision(17) << x;
  return s.str();
}

//! The LAMMPS input, written from the same constants as the polydem run.
std::string lammps_input(double dt, double skin) {
  const double youngs = material.youngs_modulus();  // E = 2 G (1 + ν)
  const double e_lammps = physics::lammps_tsuji_equivalent_restitution(restitution);
  std::ostringstream in;
  in << "# Written by tests/test_lammps_peer.cpp: polydem's parameters in LAMMPS (29 Sep 2021) terms.\n"
     << "units         si\n"
     << "atom_style    sphere\n"
     << "dimension     3\n"
     << "boundary      p p p\n"
     << "newton        on\n"
     << "comm_modify   vel yes\n"
     << "read_data     config.data\n"
     << "# G = " << number(material.shear_modulus) << ", nu = " << number(material.poisson_ratio)
     << ": E = 2 G (1 + nu); e = " << number(restitution) << " in polydem (alpha solved exactly) is\n"
     << "# e_lammps = " << number(e_lammps) << " for LAMMPS's Tsuji polynomial (same alpha)\n"
     << "pair_style    granular\n"
     << "pair_coeff    * * hertz/material " << number(youngs) << " " << number(e_lammps) << " "
     << number(material.poisson_ratio) << " tangential mindlin NULL " << number(tangential_damping) << " "
     << number(friction) << " damping tsuji limit_damping\n"
     << "neighbor      " << number(skin) << " bin\n"
     << "neigh_modify  delay 0 every 1 check yes\n"
     << "timestep      " << number(dt) << "\n"
     << "fix           1 all nve/sphere\n"
     << "thermo_style  custom step ke\n"
     << "thermo_modify format float %.17g\n"
     << "thermo        " << dump_every << "\n"
     << "dump          d1 all custom " << dump_every
     << " traj.dump id radius mass x y z vx vy vz omegax omegay omegaz fx fy fz tqx tqy tqz\n"
     << "dump_modify   d1 sort id format float %.17g\n"
     << "run           " << steps << "\n";
  return in.str();
}

std::string make_work_directory() {
  std::string templ = (std::filesystem::temp_directory_path() / ("polydem_lammps_peer_" + std::string(6, 'X'))).string();  // mkdtemp template
  if (!mkdtemp(templ.data())) return "";
  return templ;
}

}  // namespace

TEST(LammpsPeer, PolydisperseDensePackingForcesAndTrajectoryMatchLammps) {
  ASSERT_EQ(std::system("command -v lmp > /dev/null 2>&1"), 0)
      << "LAMMPS binary `lmp` not found on PATH. This test compares against Debian's LAMMPS (29 Sep 2021): "
         "install it with `apt-get install lammps`.";

  // ---- The configuration ------------------------------------------------------------------------
  const Packing packing = make_packing();
  const HostParticles& h0 = packing.particles;
  const int n = static_cast<int>(h0.size());
  const double r_max = *std::max_element(h0.radius.begin(), h0.radius.end());
  const double m_min = *std::min_element(h0.mass.begin(), h0.mass.end());
  const double dt = physics::automatic_timestep(material, m_min, r_max);
  const double skin = list_skin_fraction * packing.d_min;
  // One image per pair in both codes: the largest cut-off must stay under half the box.
  for (int d = 0; d < 3; ++d) ASSERT_LT(2.0 * r_max + skin, 0.5 * packing.box.length[d]);

  const std::string dir = make_work_directory();
  ASSERT_FALSE(dir.empty()) << "cannot create a temporary directory";
  write_lammps_data(dir + "/config.data", packing.box, h0, "polydem test_lammps_peer configuration");
  {
    std::ofstream in(dir + "/in.lammps");
    in << lammps_input(dt, skin);
  }

  // ---- LAMMPS -----------------------------------------------------------------------------------
  const std::string command = "cd '" + dir +
                              "' && "
                              "lmp -in in.lammps -log log.lammps -screen none > lmp.out 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << "LAMMPS failed: see " << dir << "/lmp.out and log.lammps";
  const std::vector<Frame> frames = read_dump(dir + "/traj.dump");
  ASSERT_EQ(static_cast<int>(frames.size()), steps / dump_every + 1) << "incomplete " << dir << "/traj.dump";

  // ---- polydem, from the same data file -----------------------------------------------------------
  const LammpsData data = read_lammps_data(dir + "/config.data");
  ASSERT_EQ(static_cast<int>(data.particles.size()), n);
  const auto candidates = pairs_within(data.box, data.particles, skin);
  SimulationState state;
  state.box = data.box;
  state.timestep = dt;
  state.particles.copy_from_host(data.particles);
  Simulation sim(std::move(state), IntegratorSettings{});
  // LAMMPS 2021's tangential update, so that the whole law is compared bit for bit.
  const auto params = physics::make_hertz_mindlin_params(material, restitution, tangential_damping, friction,
                                                         physics::TangentialUpdate::lammps2021);
  const std::set<std::pair<int, int>> listed(candidates.begin(), candidates.end());
  auto contacts = std::make_shared<FixedListContacts>(params, fixed_list(n, candidates));
  auto census = std::make_shared<ContactCensus>(*contacts);
  sim.add_module(census);  // before the contacts: it sees the history the step starts from
  sim.add_module(contacts);
  sim.setup();

  double mass_error = 0.0;
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(data.particles.radius[i], frames[0].radius[i]) << "id " << i + 1;
    mass_error = std::max(mass_error, std::fabs(data.particles.mass[i] / frames[0].mass[i] - 1.0));
  }

  const double floor_fraction = 1e-3;  // see NOTES.md: the floor of the per-particle relative error
  std::cout << "LammpsPeer: " << n << " spheres, box " << data.box.length[0] << " m, d_min " << packing.d_min
            << " m, dt " << dt << " s, " << candidates.size() << " listed pairs, e_lammps "
            << number(physics::lammps_tsuji_equivalent_restitution(restitution)) << " (alpha "
            << number(params.damping_alpha) << "), mass rel. diff " << mass_error << "\n";
  std::cout << " step        x/d_min       v             omega         f             torque\n";
  double worst_x = 0.0, worst_v = 0.0, worst_w = 0.0, worst_f = 0.0, worst_t = 0.0;
  for (const Frame& fr : frames) {
    if (fr.step > 0) ASSERT_EQ(sim.run(dump_every), dump_every);
    ASSERT_EQ(sim.state().step, fr.step);
    const HostParticles p = sim.state().particles.copy_to_host();
    // The fixed list is enough: no pair outside it touches (checked at every compared step).
    for (auto [i, j] : pairs_within(data.box, p, 0.0))
      ASSERT_TRUE(listed.count({i, j}))
          << "pair " << i + 1 << "-" << j + 1 << " touches at step " << fr.step << " but was not listed";
    double ex = 0.0;
    for (int i = 0; i < n; ++i)
      ex = std::max(ex, std::sqrt(norm2(data.box.minimum_image(p.position[i] - fr.x[i]))) / packing.d_min);
    const double ev = relative_error(p.velocity, fr.v, floor_fraction);
    const double ew = relative_error(p.angular_velocity, fr.omega, floor_fraction);
    const double ef = relative_error(p.force, fr.f, floor_fraction);
    const double et = relative_error(p.torque, fr.torque, floor_fraction);
    std::cout << std::setw(5) << fr.step << std::scientific << std::setprecision(2) << "   " << std::setw(12)
              << ex << "  " << std::setw(12) << ev << "  " << std::setw(12) << ew << "  " << std::setw(12)
              << ef << "  " << std::setw(12) << et << std::defaultfloat << std::setprecision(6) << "\n";
    if (fr.step == 0) {
      // Step 0: the same state in both codes, so only the rounding of the contact law differs.
      EXPECT_LE(ef, 1e-10) << "step-0 forces";
      EXPECT_LE(et, 1e-10) << "step-0 torques";
      EXPECT_EQ(ex, 0.0);
      EXPECT_EQ(ev, 0.0);
      EXPECT_EQ(ew, 0.0);
      // Contacts through a periodic image differ at ~1e-12: LAMMPS forms x_i − (x_j ± L) with a
      // rounded ghost x_j ± L, polydem (x_i − x_j) ∓ L. Without them, only the summation order differs.
      const std::vector<bool> image = has_image_contact(data.box, p, candidates);
      std::vector<Vec3> pf, lf;
      for (int i = 0; i < n; ++i)
        if (!image[i]) pf.push_back(p.force[i]), lf.push_back(fr.f[i]);
      const double ef_direct = relative_error(pf, lf, floor_fraction);
      std::cout << "       forces of the " << pf.size()
                << " particles without a contact through a periodic image: " << ef_direct << "\n";
      EXPECT_LE(ef_direct, 1e-13) << "step-0 forces, no periodic-image contact";
    } else {
      worst_x = std::max(worst_x, ex);
      worst_v = std::max(worst_v, ev);
      worst_w = std::max(worst_w, ew);
      worst_f = std::max(worst_f, ef);
      worst_t = std::max(worst_t, et);
    }
  }
  // Trajectory tolerances: about 100x the errors measured over these 100 steps (NOTES.md).
  EXPECT_LE(worst_x, 2e-13) << "positions";
  EXPECT_LE(worst_v, 2e-10) << "velocities";
  EXPECT_LE(worst_w, 1e-10) << "angular velocities";
  EXPECT_LE(worst_f, 2e-9) << "forces";
  EXPECT_LE(worst_t, 5e-9) << "torques";

  // The configuration does what it is meant to: many contacts, sliding, clamped normal forces.
  const auto [fewest, most] =
      std::minmax_element(census->contacts_per_pass.begin(), census->contacts_per_pass.end());
  std::cout << "LammpsPeer: contacts per step " << *fewest << ".." << *most
            << " (step 0: " << census->contacts_per_pass.front() << "), pairs that touched "
            << census->touched.size() << " (new " << census->touched.size() - census->initial.size()
            << ", opened " << census->opened.size() << ")"
            << ", sliding pairs " << census->sliding_pairs.size() << " (" << census->sliding_contact_steps
            << " contact-steps), clamped pairs " << census->clamped_pairs.size() << " ("
            << census->clamped_contact_steps << " contact-steps)\n";
  EXPECT_GE(census->contacts_per_pass.front(), 300);
  EXPECT_GE(census->sliding_pairs.size(), 20u);
  EXPECT_GE(census->clamped_pairs.size(), 10u);
  EXPECT_GE(census->touched.size() - census->initial.size(), 1u) << "no contact forms during the run";
  EXPECT_GE(census->opened.size(), 1u) << "no contact opens during the run";

  // The LAMMPS files stay for a failure, or when POLYDEM_KEEP_LAMMPS is set.
  if (!::testing::Test::HasFailure() && !std::getenv("POLYDEM_KEEP_LAMMPS"))
    std::filesystem::remove_all(dir);
  else
    std::cout << "LammpsPeer: LAMMPS files kept in " << dir << "\n";
}
