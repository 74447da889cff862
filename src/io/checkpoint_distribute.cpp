#include "io/checkpoint_distribute.hpp"

#include <map>
#include <string>
#include <vector>

#include "comm/distribute.hpp"

namespace polydem::app {

namespace {

void broadcast_string(std::string& s, MPI_Comm comm) {
  int n = static_cast<int>(s.size());
  MPI_Bcast(&n, 1, MPI_INT, 0, comm);
  s.resize(static_cast<std::size_t>(n));
  MPI_Bcast(s.data(), n, MPI_CHAR, 0, comm);
}
template <class T>
void broadcast_vector(std::vector<T>& v, MPI_Datatype type, MPI_Comm comm) {
  long long n = static_cast<long long>(v.size());
  MPI_Bcast(&n, 1, MPI_LONG_LONG, 0, comm);
  v.resize(static_cast<std::size_t>(n));
  MPI_Bcast(v.data(), static_cast<int>(n), type, 0, comm);
}

}  // namespace

Checkpoint distribute_checkpoint(const Checkpoint* on_root, const comm::Decomposition& dec) {
  MPI_Comm comm = dec.comm();
  const bool root = dec.rank() == 0;
  Checkpoint c;
  HostParticles all;
  if (root) {
    c.state.box = on_root->state.box;
    c.state.step = on_root->state.step;
    c.state.time = on_root->state.time;
    c.state.timestep = on_root->state.timestep;
    c.friction = on_root->friction;
    c.neighbor_method = on_root->neighbor_method;
    c.neighbor_levels = on_root->neighbor_levels;
    c.skin = on_root->skin;
    c.extras = on_root->extras;
    c.ranks = on_root->ranks;
    c.grid = on_root->grid;
    c.rank_counts = on_root->rank_counts;
    c.rank_levels = on_root->rank_levels;
    all = on_root->state.particles.copy_to_host();
  }
  MPI_Bcast(&c.state.box, static_cast<int>(sizeof(PeriodicBox) / sizeof(double)), MPI_DOUBLE, 0, comm);
  long long step = c.state.step;
  MPI_Bcast(&step, 1, MPI_LONG_LONG, 0, comm);
  c.state.step = step;
  double scalars[4] = {c.state.time, c.state.timestep, c.friction, c.skin};
  MPI_Bcast(scalars, 4, MPI_DOUBLE, 0, comm);
  c.state.time = scalars[0];
  c.state.timestep = scalars[1];
  c.friction = scalars[2];
  c.skin = scalars[3];
  MPI_Bcast(&c.ranks, 1, MPI_INT, 0, comm);
  MPI_Bcast(c.grid.data(), 3, MPI_INT, 0, comm);
  broadcast_string(c.neighbor_method, comm);
  broadcast_vector(c.rank_counts, MPI_LONG_LONG, comm);
  broadcast_vector(c.rank_levels, MPI_INT, comm);
  {
    std::vector<std::string> keys;
    std::vector<double> values;
    std::vector<std::string> string_keys, string_values;
    for (const auto& [k, v] : c.extras.numbers) {
      keys.push_back(k);
      values.push_back(v);
    }
    for (const auto& [k, v] : c.extras.strings) {
      string_keys.push_back(k);
      string_values.push_back(v);
    }
    std::string joined;
    for (const auto* list : {&keys, &string_keys, &string_values})
      for (const auto& s : *list) joined += s + '\n';
    broadcast_string(joined, comm);
    broadcast_vector(values, MPI_DOUBLE, comm);
    int sizes[3] = {static_cast<int>(keys.size()), static_cast<int>(string_keys.size()),
                    static_cast<int>(string_values.size())};
    MPI_Bcast(sizes, 3, MPI_INT, 0, comm);
    std::vector<std::string> words;
    std::size_t start = 0;
    for (std::size_t k = 0; k < joined.size(); ++k)
      if (joined[k] == '\n') {
        words.push_back(joined.substr(start, k - start));
        start = k + 1;
      }
    c.extras = CheckpointExtras{};
    for (int k = 0; k < sizes[0]; ++k) c.extras.numbers[words[static_cast<std::size_t>(k)]] = values[static_cast<std::size_t>(k)];
    for (int k = 0; k < sizes[1]; ++k)
      c.extras.strings[words[static_cast<std::size_t>(sizes[0] + k)]] = words[static_cast<std::size_t>(sizes[0] + sizes[1] + k)];
  }
  // The writer's rank count keeps each rank's run of particles in its order (bitwise continuation);
  // any other count deals them out by position.
  const bool same_ranks = c.ranks == dec.ranks() && c.grid == dec.grid();
  c.neighbor_levels = same_ranks ? c.rank_levels[static_cast<std::size_t>(dec.rank())] : c.rank_levels[0];
  std::vector<int> destination;
  std::map<GlobalId, int> destination_of;
  if (root) {
    std::size_t i = 0;
    for (std::size_t r = 0; r < c.rank_counts.size(); ++r)
      for (std::int64_t k = 0; k < c.rank_counts[r]; ++k, ++i)
        destination.push_back(same_ranks ? static_cast<int>(r) : dec.owner_of(c.state.box, all.position[i]));
    for (std::size_t j = 0; j < all.size(); ++j) destination_of[all.id[j]] = destination[j];
  }
  c.state.particles.copy_from_host(comm::scatter_particles_to(all, destination, comm));
  c.list = neighbor::NeighborList{};  // rebuilt from the records, unless this rank's own state came
  // The writer's decomposition, and each writer rank's own contact state stored: every rank
  // takes its list, history, rebuild reference and ghost send lists back (no rebuild).
  int has_local = root && same_ranks && !on_root->local_sizes.empty() ? 1 : 0;
  MPI_Bcast(&has_local, 1, MPI_INT, 0, comm);
  long long version = root ? on_root->format_version : 0;
  MPI_Bcast(&version, 1, MPI_LONG_LONG, 0, comm);
  c.format_version = version;
  const std::size_t ranks = static_cast<std::size_t>(dec.ranks());
  // Records, packed (carrier, partner, value[, slot]) per destination rank: each writer rank's own
  // records (their slots index its list) to that rank when it takes its state back from a
  // format-5 file; otherwise each record to its carrier's rank, for the rebuild. Formats 3 and 4
  // hold the history in the rank runs: none are sent then.
  const bool by_writer = has_local && version >= 5;
  if (!has_local || by_writer) {
    std::vector<int> counts(ranks, 0), displs(ranks, 0);
    std::vector<double> send;
    if (root) {
      std::vector<std::vector<std::size_t>> by_rank(ranks);
      std::size_t k = 0;
      if (by_writer) {
        for (std::size_t r = 0; r < ranks; ++r)
          for (std::int64_t m = 0; m < on_root->record_rank_counts[r]; ++m) by_rank[r].push_back(k++);
      } else {
        for (; k < on_root->record_carrier.size(); ++k)
          by_rank[static_cast<std::size_t>(destination_of.at(on_root->record_carrier[k]))].push_back(k);
      }
      for (std::size_t r = 0; r < ranks; ++r) {
        displs[r] = static_cast<int>(send.size());
        for (std::size_t m : by_rank[r]) {
          send.push_back(static_cast<double>(on_root->record_carrier[m]));
          send.push_back(static_cast<double>(on_root->record_partner[m]));
          for (int d = 0; d < 3; ++d) send.push_back(on_root->record_value[3 * m + static_cast<std::size_t>(d)]);
          if (by_writer) send.push_back(static_cast<double>(on_root->record_slot[m]));
        }
        counts[r] = static_cast<int>(send.size()) - displs[r];
      }
    }
    int mine = 0;
    MPI_Scatter(counts.data(), 1, MPI_INT, &mine, 1, MPI_INT, 0, comm);
    std::vector<double> receive(static_cast<std::size_t>(mine));
    MPI_Scatterv(send.data(), counts.data(), displs.data(), MPI_DOUBLE, receive.data(), mine, MPI_DOUBLE, 0, comm);
    const std::size_t stride = by_writer ? 6 : 5;
    for (std::size_t k = 0; k + stride <= receive.size(); k += stride) {
      c.record_carrier.push_back(static_cast<GlobalId>(receive[k]));
      c.record_partner.push_back(static_cast<GlobalId>(receive[k + 1]));
      for (int d = 0; d < 3; ++d) c.record_value.push_back(receive[k + 2 + static_cast<std::size_t>(d)]);
      if (by_writer) c.record_slot.push_back(static_cast<int>(receive[k + 5]));
    }
  }
  if (has_local) {
    std::vector<int> int_counts(ranks, 0), int_displs(ranks, 0), real_counts(ranks, 0), real_displs(ranks, 0);
    if (root) {
      int int_at = 0, real_at = 0;
      for (std::size_t r = 0; r < ranks; ++r) {
        int_counts[r] = static_cast<int>(on_root->local_sizes[2 * r]);
        real_counts[r] = static_cast<int>(on_root->local_sizes[2 * r + 1]);
        int_displs[r] = int_at;
        real_displs[r] = real_at;
        int_at += int_counts[r];
        real_at += real_counts[r];
      }
    }
    int sizes[2] = {0, 0};
    MPI_Scatter(int_counts.data(), 1, MPI_INT, &sizes[0], 1, MPI_INT, 0, comm);
    MPI_Scatter(real_counts.data(), 1, MPI_INT, &sizes[1], 1, MPI_INT, 0, comm);
    std::vector<std::int64_t> ints(static_cast<std::size_t>(sizes[0]));
    std::vector<double> reals(static_cast<std::size_t>(sizes[1]));
    MPI_Scatterv(root ? on_root->local_ints.data() : nullptr, int_counts.data(), int_displs.data(), MPI_INT64_T,
                 ints.data(), sizes[0], MPI_INT64_T, 0, comm);
    MPI_Scatterv(root ? on_root->local_reals.data() : nullptr, real_counts.data(), real_displs.data(), MPI_DOUBLE,
                 reals.data(), sizes[1], MPI_DOUBLE, 0, comm);
    const RecordSlice own{c.record_slot.data(), c.record_value.data(), c.record_slot.size()};
    adopt_rank_local(ints.data(), ints.size(), reals.data(), reals.size(), by_writer ? &own : nullptr, c);
  }
  return c;
}

}  // namespace polydem::app
