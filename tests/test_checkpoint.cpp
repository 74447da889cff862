// Checkpoint and restart: N steps + checkpoint + load into a fresh Simulation and ContactModule +
// N steps equals 2N uninterrupted steps bitwise; damaged or mismatched files give clear errors;
// a write killed half-way leaves the previous checkpoint readable and restartable; the stop flag
// of SIGTERM/SIGINT ends a run between steps.
#include <gtest/gtest.h>

#include <cstring>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numeric>
#include <random>
#include <thread>
#include <tuple>
#include <algorithm>

#include "packing_fixture.hpp"
#include "io/checkpoint.hpp"
#include "io/checkpoint_restore.hpp"
#include "io/checkpoint_writer.hpp"
#include "protocol/sample.hpp"
#include "app/signals.hpp"
#include "contact_test_rig.hpp"

using namespace polydem;
using namespace polydem::testing;
namespace fs = std::filesystem;

namespace {

fs::path fresh_directory(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("polydem_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

app::ContactSettings gas_settings(int levels) {
  app::ContactSettings settings;
  settings.method = "multi";
  settings.levels = levels;
  settings.skin = 0.02e-3;
  settings.max_overlap_ratio = 1.0;
  return settings;
}

struct GasRun {
  std::unique_ptr<app::Simulation> sim;
  std::shared_ptr<app::ContactModule> contacts;
};

//! A run set up the way the driver starts a stage (levels 0: the automatic choice).
GasRun start_gas() {
  GasRun r;
  r.sim = std::make_unique<app::Simulation>(gas_state(), IntegratorSettings{});
  r.contacts = std::make_shared<app::ContactModule>(gas_settings(0), paper_material(0.5, 0.3));
  r.sim->add_module(r.contacts);
  r.sim->setup();
  return r;
}

//! A fresh Simulation and ContactModule continued from a checkpoint file, as a restart does.
GasRun resume_from(const std::string& path, std::int64_t expected_particles = 1000) {
  app::Checkpoint checkpoint = app::load_checkpoint(path, expected_particles);
  GasRun r;
  r.contacts = std::make_shared<app::ContactModule>(gas_settings(checkpoint.neighbor_levels),
                                                    paper_material(0.5, 0.9 /* replaced by the saved μ */));
  app::restore_contacts(checkpoint, *r.contacts);
  r.sim = std::make_unique<app::Simulation>(std::move(checkpoint.state), IntegratorSettings{});
  r.sim->add_module(r.contacts);
  return r;  // no setup(): the saved forces are those the next half kick uses
}

HostParticles by_id(const Particles& particles) {
  const HostParticles p = particles.copy_to_host();
  std::vector<std::size_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return p.id[a] < p.id[b]; });
  HostParticles sorted;
  sorted.resize(p.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    sorted.id[k] = p.id[order[k]];
    sorted.position[k] = p.position[order[k]];
    sorted.velocity[k] = p.velocity[order[k]];
    sorted.angular_velocity[k] = p.angular_velocity[order[k]];
  }
  return sorted;
}

//! A state on the host (no Views: it outlives Kokkos in a static).
struct HostState {
  std::int64_t step = 0;
  double time = 0.0;
  PeriodicBox box;
  HostParticles particles;  //!< in id order
};
HostState host_state(const app::SimulationState& s) { return HostState{s.step, s.time, s.box, by_id(s.particles)}; }

void expect_bitwise_equal(const app::SimulationState& state, const HostState& b) {
  const HostState a = host_state(state);
  EXPECT_EQ(a.step, b.step);
  EXPECT_EQ(a.time, b.time);
  for (int d = 0; d < 3; ++d) EXPECT_EQ(a.box.length[d], b.box.length[d]);
  const HostParticles &x = a.particles, &y = b.particles;
  ASSERT_EQ(x.size(), y.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    ASSERT_EQ(x.id[i], y.id[i]);
    for (int d = 0; d < 3; ++d) {
      ASSERT_EQ(x.position[i][d], y.position[i][d]) << "id " << x.id[i];
      ASSERT_EQ(x.velocity[i][d], y.velocity[i][d]) << "id " << x.id[i];
      ASSERT_EQ(x.angular_velocity[i][d], y.angular_velocity[i][d]) << "id " << x.id[i];
    }
  }
}

constexpr int kHalf = 600;

//! The state after 2 × kHalf uninterrupted steps (computed once).
const HostState& uninterrupted() {
  static const HostState reference = [] {
    GasRun r = start_gas();
    r.sim->run(2 * kHalf);
    EXPECT_GT(r.contacts->rebuilds(), 6);
    return host_state(r.sim->state());
  }();
  return reference;
}

//! kHalf steps, then a checkpoint in `dir`; returns its path.
std::string checkpoint_after_half(const fs::path& dir, app::CheckpointExtras extras = {}) {
  GasRun r = start_gas();
  r.sim->run(kHalf);
  app::CheckpointWriter writer(dir.string(), 3, MPI_COMM_SELF);
  return writer.write(r.sim->state(), *r.contacts, extras);
}

std::string expect_load_error(const std::string& path, std::int64_t expected = -1) {
  try {
    app::load_checkpoint(path, expected);
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << "the message must name the file: " << what;
    return what;
  }
  ADD_FAILURE() << "no error for " << path;
  return "";
}

//! The content_checksum attribute of a checkpoint file, read with the C API.
long long stored_checksum(const std::string& path) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const hid_t a = H5Aopen(f, "content_checksum", H5P_DEFAULT);
  long long value = 0;
  H5Aread(a, H5T_NATIVE_LLONG, &value);
  H5Aclose(a);
  H5Fclose(f);
  return value;
}

}  // namespace

TEST(Checkpoint, RestartContinuesBitwiseIntoAFreshSimulation) {
  const fs::path dir = fresh_directory("checkpoint_bitwise");
  app::CheckpointExtras extras;
  extras.numbers["stage"] = 2;
  extras.numbers["servo_integral"] = -1.25e-7;
  extras.strings["stage_type"] = "triaxial";
  const std::string path = checkpoint_after_half(dir, extras);
  EXPECT_EQ(app::latest_checkpoint(dir.string()), path);

  GasRun resumed = resume_from(path);
  EXPECT_EQ(resumed.sim->state().step, kHalf);
  const long long builds_at_restart = resumed.contacts->rebuilds();
  resumed.sim->run(kHalf);
  EXPECT_GT(resumed.contacts->rebuilds(), builds_at_restart + 2) << "the continued run must rebuild its lists";
  expect_bitwise_equal(resumed.sim->state(), uninterrupted());

  const app::Checkpoint loaded = app::load_checkpoint(path);
  EXPECT_EQ(loaded.extras.numbers, extras.numbers);
  EXPECT_EQ(loaded.extras.strings, extras.strings);
  EXPECT_EQ(loaded.friction, 0.3);
  fs::remove_all(dir);
}

// The writer streams every array through a block buffer and hashes each block on its way into the
// file, in the format's order: written in blocks of 7 rows (every array crosses block boundaries, the last
// block is partial), the file holds the same data and checksum as one written in a single block,
// loads, and continues the run bitwise.
TEST(Checkpoint, StreamedInSmallBlocksTheFileHoldsTheSameDataAndContinuesBitwise) {
  const fs::path one = fresh_directory("checkpoint_one_block"), small = fresh_directory("checkpoint_small_blocks");
  const std::int64_t before = app::set_checkpoint_block_rows(1 << 30);
  const std::string whole = checkpoint_after_half(one);
  app::set_checkpoint_block_rows(7);
  const std::string blocks = checkpoint_after_half(small);
  app::set_checkpoint_block_rows(before);

  EXPECT_EQ(stored_checksum(whole), stored_checksum(blocks));
  const app::Checkpoint a = app::load_checkpoint(whole), b = app::load_checkpoint(blocks);
  ASSERT_GT(a.list.pairs(), 7 * 3) << "too few slots to cross blocks";
  const HostParticles pa = a.state.particles.copy_to_host(), pb = b.state.particles.copy_to_host();
  EXPECT_EQ(pa.id, pb.id);
  EXPECT_EQ(pa.level, pb.level);
  EXPECT_EQ(pa.radius, pb.radius);
  ASSERT_EQ(pa.size(), pb.size());
  EXPECT_EQ(0, std::memcmp(pa.position.data(), pb.position.data(), pa.size() * sizeof(Vec3)));
  EXPECT_EQ(0, std::memcmp(pa.angular_velocity.data(), pb.angular_velocity.data(), pa.size() * sizeof(Vec3)));
  EXPECT_EQ(a.record_carrier, b.record_carrier);
  EXPECT_EQ(a.record_value, b.record_value);
  const auto host_history = [](const app::Checkpoint& c) {
    const auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), c.tangential_history);
    return std::vector<double>(h.data(), h.data() + h.span());
  };
  EXPECT_EQ(host_history(a), host_history(b));

  GasRun resumed = resume_from(blocks);
  resumed.sim->run(kHalf);
  expect_bitwise_equal(resumed.sim->state(), uninterrupted());
  fs::remove_all(one);
  fs::remove_all(small);
}

// Format 5 stores the tangential history once, as the pair records with their slots. Against the
// live run: the history a loaded file puts back is the run's own, slot by slot, bitwise.
TEST(Checkpoint, TheHistoryComesBackFromTheRecordsSlotBySlotBitwise) {
  const fs::path dir = fresh_directory("checkpoint_history_records");
  GasRun r = start_gas();
  r.sim->run(kHalf);
  const auto live = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), r.contacts->forces().tangential_history());
  std::size_t nonzero = 0;
  for (std::size_t s = 0; s < live.extent(0); ++s) nonzero += live(s, 0) != 0.0 || live(s, 1) != 0.0 || live(s, 2) != 0.0;
  ASSERT_GT(nonzero, 10u) << "too few contacts with a history";
  app::CheckpointWriter writer(dir.string(), 1, MPI_COMM_SELF);
  const std::string path = writer.write(r.sim->state(), *r.contacts);
  const app::Checkpoint c = app::load_checkpoint(path);
  EXPECT_EQ(c.format_version, 5);
  EXPECT_EQ(c.record_slot.size(), nonzero);
  ASSERT_EQ(c.record_rank_counts, std::vector<std::int64_t>{static_cast<std::int64_t>(nonzero)});
  const auto back = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), c.tangential_history);
  ASSERT_EQ(back.extent(0), live.extent(0));
  // Equal as numbers in every slot, so bitwise wherever non-zero. A history that is zero in every
  // component is no record (history_records) and comes back +0 where the run may have held -0,
  // as after every list rebuild.
  std::size_t differing = 0;
  for (std::size_t s = 0; s < live.extent(0); ++s)
    for (int d = 0; d < 3; ++d) differing += !(back(s, d) == live(s, d));
  EXPECT_EQ(differing, 0u);
  // Both orientations occur (the slot's row is the carrier, or the partner), so the sign is tested.
  const auto negative = std::count_if(c.record_slot.begin(), c.record_slot.end(), [](int s) { return s < 0; });
  EXPECT_GT(negative, 0);
  EXPECT_LT(static_cast<std::size_t>(negative), c.record_slot.size());
  fs::remove_all(dir);
}

// Older files still load and continue bitwise: format 4 (the history also per slot, in
// /neighbor/tangential_history; no /records/slot, rank_counts; the content checksum over the
// records and rank runs first) and format 3 (the same, hashed last). Each is made here from a
// format-5 file with the C API: the per-slot history rebuilt from the records by hand, the two
// new datasets deleted, FNV-1a recomputed over the raw datasets in the format's order. The
// same files with the other format's hash are refused.
TEST(Checkpoint, FormatTwoThreeAndFourFilesWithTheirLayoutAndChecksumOrderStillLoad) {
  const fs::path dir = fresh_directory("checkpoint_format3");
  const std::string good = checkpoint_after_half(dir);
  const auto bytes_of = [](hid_t f, const char* name) {
    const hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
    const hid_t type = H5Dget_type(d), space = H5Dget_space(d);
    std::vector<unsigned char> out(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)) * H5Tget_size(type));
    if (!out.empty()) H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
    H5Sclose(space);
    H5Tclose(type);
    H5Dclose(d);
    return out;
  };
  const auto particle_order = [](bool history) {
    std::vector<std::string> order = {
        "/particles/id", "/particles/position", "/particles/velocity", "/particles/angular_velocity",
        "/particles/force", "/particles/torque", "/particles/radius", "/particles/mass", "/particles/inertia",
        "/particles/level", "/particles/flags", "/neighbor/offsets", "/neighbor/neighbors"};
    if (history) order.push_back("/neighbor/tangential_history");
    for (const char* name : {"/rebuild/reference_position", "/particles/rank_counts", "/neighbor/rank_levels"})
      order.push_back(name);
    return order;
  };
  const auto records_order = [](bool slots) {
    std::vector<std::string> order = {"/records/carrier", "/records/partner", "/records/value"};
    if (slots) order.insert(order.end(), {"/records/slot", "/records/rank_counts"});
    for (const char* name : {"/rank_local/sizes", "/rank_local/ints", "/rank_local/reals"}) order.push_back(name);
    return order;
  };
  const auto fnv = [&](const std::string& path, long long version) {
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    std::uint64_t hash = 1469598103934665603ULL;
    std::vector<std::string> order = version >= 4 ? records_order(version >= 5) : particle_order(true);
    const std::vector<std::string> rest = version >= 4 ? particle_order(version < 5) : records_order(false);
    order.insert(order.end(), rest.begin(), rest.end());
    for (const std::string& name : order)
      for (unsigned char b : bytes_of(f, name.c_str())) hash = (hash ^ b) * 1099511628211ULL;
    H5Fclose(f);
    long long out;
    std::memcpy(&out, &hash, sizeof out);
    return out;
  };
  ASSERT_EQ(app::kCheckpointFormatVersion, 5);
  EXPECT_EQ(stored_checksum(good), fnv(good, 5));  // the file as written: format 5, its own hash

  // The format-4 layout: the history per slot from the records (value, negated where the slot's
  // row is the partner: slot -1 - s), the slots and per-rank counts gone.
  const std::string old_layout = (dir / "old_layout.h5").string();
  fs::copy_file(good, old_layout);
  {
    const hid_t f = H5Fopen(old_layout.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const auto slot_bytes = bytes_of(f, "/records/slot"), value_bytes = bytes_of(f, "/records/value");
    std::vector<int> slot(slot_bytes.size() / sizeof(int));
    std::vector<double> value(value_bytes.size() / sizeof(double));
    std::memcpy(slot.data(), slot_bytes.data(), slot_bytes.size());
    std::memcpy(value.data(), value_bytes.data(), value_bytes.size());
    const std::size_t slots = bytes_of(f, "/neighbor/neighbors").size() / sizeof(int);
    std::vector<double> history(3 * slots, 0.0);
    for (std::size_t k = 0; k < slot.size(); ++k) {
      const std::size_t s = static_cast<std::size_t>(slot[k] >= 0 ? slot[k] : -1 - slot[k]);
      ASSERT_LT(s, slots);
      for (int d = 0; d < 3; ++d) history[3 * s + d] = slot[k] >= 0 ? value[3 * k + d] : -value[3 * k + d];
    }
    ASSERT_GT(slot.size(), 0u) << "the records must be non-empty for the orders to differ";
    const hsize_t dims[2] = {static_cast<hsize_t>(slots), 3};
    const hid_t space = H5Screate_simple(2, dims, nullptr);
    const hid_t d = H5Dcreate2(f, "/neighbor/tangential_history", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT,
                               H5P_DEFAULT);
    H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, history.data());
    H5Dclose(d);
    H5Sclose(space);
    H5Ldelete(f, "/records/slot", H5P_DEFAULT);
    H5Ldelete(f, "/records/rank_counts", H5P_DEFAULT);
    H5Fclose(f);
  }
  const auto relabel = [&](const std::string& name, long long version, long long checksum) {
    const std::string path = (dir / name).string();
    fs::copy_file(old_layout, path);
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    // Format 2 had no /rank_local; a one-rank file's runs are empty, so its hash is format 3's.
    if (version == 2) H5Ldelete(f, "/rank_local", H5P_DEFAULT);
    for (const auto& [attribute, value] : {std::pair<const char*, long long>{"format_version", version},
                                           std::pair<const char*, long long>{"content_checksum", checksum}}) {
      const hid_t a = H5Aopen(f, attribute, H5P_DEFAULT);
      H5Awrite(a, H5T_NATIVE_LLONG, &value);
      H5Aclose(a);
    }
    H5Fclose(f);
    return path;
  };
  const long long v4 = fnv(old_layout, 4), v3 = fnv(old_layout, 3);
  ASSERT_NE(v3, v4);
  for (const auto& [name, version, hash] : {std::tuple<const char*, long long, long long>{"four.h5", 4, v4},
                                            std::tuple<const char*, long long, long long>{"three.h5", 3, v3},
                                            std::tuple<const char*, long long, long long>{"two.h5", 2, v3}}) {
    GasRun resumed = resume_from(relabel(name, version, hash));
    resumed.sim->run(kHalf);
    expect_bitwise_equal(resumed.sim->state(), uninterrupted());
  }
  EXPECT_NE(expect_load_error(relabel("four_with_three.h5", 4, v3)).find("checksum mismatch"), std::string::npos);
  EXPECT_NE(expect_load_error(relabel("three_with_four.h5", 3, v4)).find("checksum mismatch"), std::string::npos);
  // The old layout under the label 5 lacks the slots: refused by name.
  EXPECT_NE(expect_load_error(relabel("five_old_layout.h5", 5, v4)).find("slot"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Checkpoint, DamagedOrMismatchedFilesGiveClearErrors) {
  const fs::path dir = fresh_directory("checkpoint_errors");
  const std::string good = checkpoint_after_half(dir);

  EXPECT_NE(expect_load_error((dir / "absent.h5").string()).find("no such file"), std::string::npos);
  EXPECT_NE(expect_load_error(good, 999).find("holds 1000 particles, expected 999"), std::string::npos);

  const std::string truncated = (dir / "truncated.h5").string();
  fs::copy_file(good, truncated);
  fs::resize_file(truncated, fs::file_size(truncated) / 2);
  EXPECT_NE(expect_load_error(truncated).find("truncated or corrupt"), std::string::npos);

  const std::string text = (dir / "text.h5").string();
  std::ofstream(text) << "not HDF5 at all\n";
  EXPECT_NE(expect_load_error(text).find("not a readable HDF5 file"), std::string::npos);

  const auto edit = [&](const std::string& name, const std::function<void(hid_t)>& change) {
    const std::string path = (dir / name).string();
    fs::copy_file(good, path);
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    change(f);
    H5Fclose(f);
    return path;
  };
  const std::string version = edit("version.h5", [](hid_t f) {
    const long long other = 99;
    const hid_t a = H5Aopen(f, "format_version", H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_LLONG, &other);
    H5Aclose(a);
  });
  EXPECT_NE(expect_load_error(version).find("format version 99, this polydem reads versions " +
                                                std::to_string(app::kCheckpointOldestReadVersion) + " to " +
                                                std::to_string(app::kCheckpointFormatVersion)), std::string::npos);

  const std::string missing = edit("missing.h5", [](hid_t f) { H5Ldelete(f, "/particles/velocity", H5P_DEFAULT); });
  EXPECT_NE(expect_load_error(missing).find("dataset 'velocity' is missing"), std::string::npos);

  const std::string flipped = edit("flipped.h5", [](hid_t f) {
    const hid_t d = H5Dopen2(f, "/particles/position", H5P_DEFAULT);
    std::vector<double> x(3000);
    H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, x.data());
    x[1234] = std::nextafter(x[1234], 1.0);  // one ulp: HDF5 itself cannot notice
    H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, x.data());
    H5Dclose(d);
  });
  EXPECT_NE(expect_load_error(flipped).find("checksum mismatch"), std::string::npos);

  // A restart module that would build other lists is refused too.
  const app::Checkpoint checkpoint = app::load_checkpoint(good);
  app::ContactModule other(gas_settings(checkpoint.neighbor_levels + 1), paper_material(0.5, 0.3));
  try {
    app::restore_contacts(checkpoint, other);
    ADD_FAILURE() << "another level count was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("levels = " + std::to_string(checkpoint.neighbor_levels)),
              std::string::npos)
        << e.what();
  }
  fs::remove_all(dir);
}

TEST(Checkpoint, KeepsTheNewestKAndLatestNamesTheNewest) {
  const fs::path dir = fresh_directory("checkpoint_keep");
  GasRun r = start_gas();
  auto writer = std::make_shared<app::CheckpointWriter>(dir.string(), 2, MPI_COMM_SELF);
  r.sim->add_module(std::make_shared<app::CheckpointOutput>(writer, 5, r.contacts, [](const app::SimulationState& s) {
    app::CheckpointExtras e;
    e.numbers["written_at"] = static_cast<double>(s.step);
    return e;
  }));
  r.sim->run(22);
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(dir)) files.push_back(entry.path().filename().string());
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"checkpoint_0000000015.h5", "checkpoint_0000000020.h5", "latest"}));
  EXPECT_EQ(app::latest_checkpoint(dir.string()), (dir / "checkpoint_0000000020.h5").string());
  EXPECT_EQ(app::load_checkpoint(app::latest_checkpoint(dir.string())).extras.numbers.at("written_at"), 20.0);
  EXPECT_THROW(app::latest_checkpoint((dir / "nothing_here").string()), std::runtime_error);
  fs::remove_all(dir);
}

TEST(Checkpoint, AnUnfinishedWriteLeavesThePreviousCheckpointRestartable) {
  const fs::path dir = fresh_directory("checkpoint_unfinished");
  const std::string good = checkpoint_after_half(dir);
  // What a write killed before its rename leaves: a partial file under the temporary name.
  const std::string partial = (dir / (app::CheckpointWriter::file_name(kHalf + 100) + ".tmp.4242")).string();
  fs::copy_file(good, partial);
  fs::resize_file(partial, fs::file_size(partial) / 3);
  EXPECT_EQ(app::latest_checkpoint(dir.string()), good);
  GasRun resumed = resume_from(app::latest_checkpoint(dir.string()));
  resumed.sim->run(kHalf);
  expect_bitwise_equal(resumed.sim->state(), uninterrupted());
  fs::remove_all(dir);
}

TEST(Checkpoint, AWriterKilledMidWriteLeavesTheLatestCheckpointRestartable) {
  const fs::path dir = fresh_directory("checkpoint_killed");
  const std::string first = checkpoint_after_half(dir);

  // A child process writes checkpoints of later steps back to back (the real writer: temporary,
  // rename, `latest`, pruning) until it is SIGKILLed, which happens as soon as one of its
  // temporary files is seen: in the middle of a write.
  GasRun source = resume_from(first);
  app::CheckpointWriter writer(dir.string(), 3, MPI_COMM_SELF);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    try {
      for (std::int64_t step = kHalf + 1;; ++step) {
        source.sim->state().step = step;
        writer.write(source.sim->state(), *source.contacts);
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "checkpoint writer child: %s\n", e.what());
      ::_exit(3);
    }
  }
  bool seen = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  int status = 0;
  while (!seen && std::chrono::steady_clock::now() < deadline && ::waitpid(child, &status, WNOHANG) == 0)
    for (const auto& entry : fs::directory_iterator(dir)) {
      const std::string name = entry.path().filename().string();
      // A temporary of the third write or later: the child is past its start-up and mid-write.
      if (name.find(".h5.tmp.") != std::string::npos &&
          name.substr(0, 21) > app::CheckpointWriter::file_name(kHalf + 2).substr(0, 21)) {
        seen = true;
        break;
      }
    }
  if (::kill(child, SIGKILL) == 0) ::waitpid(child, &status, 0);
  ASSERT_TRUE(seen) << "the child never got to write";
  ASSERT_TRUE(WIFSIGNALED(status));

  const std::string latest = app::latest_checkpoint(dir.string());
  const app::Checkpoint loaded = app::load_checkpoint(latest, 1000);
  EXPECT_GT(loaded.state.step, kHalf + 1);
  // Apart from its step, the newest checkpoint is the state of the first: restarting it with
  // the step set back continues exactly like the uninterrupted run.
  GasRun resumed = resume_from(latest);
  resumed.sim->state().step = kHalf;
  resumed.sim->run(kHalf);
  expect_bitwise_equal(resumed.sim->state(), uninterrupted());
  fs::remove_all(dir);
}

TEST(StopSignal, SigtermSetsTheFlagAndStopsTheRunBetweenSteps) {
  app::install_stop_signal_handlers();
  app::clear_stop_request();
  EXPECT_FALSE(app::stop_requested());
  GasRun r = start_gas();
  r.sim->add_module(std::make_shared<app::StopOnSignal>(MPI_COMM_WORLD));
  EXPECT_EQ(r.sim->run(3), 3);
  std::raise(SIGTERM);
  EXPECT_TRUE(app::stop_requested());
  EXPECT_EQ(app::stop_signal_name(), "SIGTERM");
  EXPECT_TRUE(app::stop_requested_on_any_rank(MPI_COMM_WORLD));
  EXPECT_EQ(app::stop_signal_on_any_rank(MPI_COMM_WORLD), SIGTERM);
  EXPECT_EQ(r.sim->run(10), 0);  // the driver now writes a checkpoint and exits
  app::clear_stop_request();
  std::raise(SIGINT);
  EXPECT_EQ(app::stop_signal_name(), "SIGINT");
  app::clear_stop_request();
  EXPECT_EQ(r.sim->run(2), 2);
}
