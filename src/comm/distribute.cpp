#include "comm/distribute.hpp"

#include <algorithm>
#include <numeric>

namespace polydem::comm {

namespace {

constexpr int kValues = 21;  // x, v, ω, f, τ (15), r, m, I, id, level, flags

void pack(const HostParticles& p, std::size_t i, double* b) {
  for (int d = 0; d < 3; ++d) {
    b[d] = p.position[i][d];
    b[3 + d] = p.velocity[i][d];
    b[6 + d] = p.angular_velocity[i][d];
    b[9 + d] = p.force[i][d];
    b[12 + d] = p.torque[i][d];
  }
  b[15] = p.radius[i];
  b[16] = p.mass[i];
  b[17] = p.inertia[i];
  b[18] = static_cast<double>(p.id[i]);
  b[19] = p.level[i];
  b[20] = p.flags[i];
}

HostParticles unpack(const std::vector<double>& buffer) {
  HostParticles p;
  const std::size_t n = buffer.size() / kValues;
  p.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double* b = &buffer[kValues * i];
    for (int d = 0; d < 3; ++d) {
      p.position[i][d] = b[d];
      p.velocity[i][d] = b[3 + d];
      p.angular_velocity[i][d] = b[6 + d];
      p.force[i][d] = b[9 + d];
      p.torque[i][d] = b[12 + d];
    }
    p.radius[i] = b[15];
    p.mass[i] = b[16];
    p.inertia[i] = b[17];
    p.id[i] = static_cast<GlobalId>(b[18]);
    p.level[i] = static_cast<int>(b[19]);
    p.flags[i] = static_cast<int>(b[20]);
  }
  return p;
}

}  // namespace

HostParticles owned_part(const HostParticles& all, const PeriodicBox& box, const Decomposition& dec) {
  HostParticles mine;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (dec.owner_of(box, all.position[i]) == dec.rank()) mine.append(all, i);
  return mine;
}

HostParticles scatter_particles(const HostParticles& on_root, const PeriodicBox& box, const Decomposition& dec) {
  std::vector<int> destination;
  if (dec.rank() == 0)
    for (std::size_t i = 0; i < on_root.size(); ++i) destination.push_back(dec.owner_of(box, on_root.position[i]));
  return scatter_particles_to(on_root, destination, dec.comm());
}

HostParticles scatter_particles_to(const HostParticles& on_root, const std::vector<int>& destination, MPI_Comm comm) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  std::vector<int> counts(static_cast<std::size_t>(ranks), 0), displs(static_cast<std::size_t>(ranks), 0);
  std::vector<double> send;
  if (rank == 0) {
    std::vector<std::vector<std::size_t>> by_rank(static_cast<std::size_t>(ranks));
    for (std::size_t i = 0; i < on_root.size(); ++i) by_rank[static_cast<std::size_t>(destination[i])].push_back(i);
    send.resize(on_root.size() * kValues);
    std::size_t k = 0;
    for (int r = 0; r < ranks; ++r) {
      displs[static_cast<std::size_t>(r)] = static_cast<int>(k * kValues);
      counts[static_cast<std::size_t>(r)] = static_cast<int>(by_rank[static_cast<std::size_t>(r)].size() * kValues);
      for (std::size_t i : by_rank[static_cast<std::size_t>(r)]) pack(on_root, i, &send[kValues * k++]);
    }
  }
  int mine = 0;
  MPI_Scatter(counts.data(), 1, MPI_INT, &mine, 1, MPI_INT, 0, comm);
  std::vector<double> receive(static_cast<std::size_t>(mine));
  MPI_Scatterv(send.data(), counts.data(), displs.data(), MPI_DOUBLE, receive.data(), mine, MPI_DOUBLE, 0, comm);
  return unpack(receive);
}

HostParticles gather_particles(const Particles& owned, MPI_Comm comm, bool by_id) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  // At most one packed copy and one HostParticles alive at a time on any rank (a 1e6-particle
  // final.data or checkpoint is written near the run's memory peak).
  HostParticles gathered;
  if (ranks == 1) {
    gathered = owned.copy_to_host();
  } else {
    std::vector<double> all;
    {
      std::vector<double> send;
      {
        const HostParticles mine = owned.copy_to_host();
        send.resize(mine.size() * kValues);
        for (std::size_t i = 0; i < mine.size(); ++i) pack(mine, i, &send[kValues * i]);
      }
      int count = static_cast<int>(send.size());
      std::vector<int> counts(static_cast<std::size_t>(ranks)), displs(static_cast<std::size_t>(ranks), 0);
      MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
      if (rank == 0) {
        std::partial_sum(counts.begin(), counts.end() - 1, displs.begin() + 1);
        all.resize(static_cast<std::size_t>(displs.back() + counts.back()));
      }
      MPI_Gatherv(send.data(), count, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE, 0, comm);
    }
    if (rank != 0) return HostParticles{};
    gathered = unpack(all);
  }
  if (!by_id) return gathered;
  // By global id: the file does not depend on the rank count.
  std::vector<std::size_t> order(gathered.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return gathered.id[a] < gathered.id[b]; });
  gathered.reorder(order);
  return gathered;
}

}  // namespace polydem::comm
