#include "comm/distribute.hpp"

#include <algorithm>
#include <numeric>
#include <type_traits>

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
  HostParticles gathered;
  if (ranks == 1) {
    gathered = owned.copy_to_host();
  } else {
    // Field by field from the owned Views straight into rank 0's result: no rank holds a packed
    // copy of its state, nor rank 0 a packed copy of everyone's beside the result (a 1e6-particle
    // final.data is written near the run's memory peak; perf/RESULTS.md, "final.data gathered by field").
    const int n = owned.size();
    std::vector<int> rows(static_cast<std::size_t>(ranks), 0);
    MPI_Gather(&n, 1, MPI_INT, rows.data(), 1, MPI_INT, 0, comm);
    std::size_t total = 0;
    for (int r : rows) total += static_cast<std::size_t>(r);
    if (rank == 0) gathered.resize(total);
    // `columns` values a row of this rank's first n rows (get(i, c)), into put(k, c) on rank 0.
    const auto field = [&](int columns, auto get, auto put) {
      std::vector<double> send(static_cast<std::size_t>(n) * static_cast<std::size_t>(columns));
      for (int i = 0; i < n; ++i)
        for (int c = 0; c < columns; ++c) send[static_cast<std::size_t>(i * columns + c)] = get(i, c);
      std::vector<int> counts(rows.size()), displs(rows.size(), 0);
      for (std::size_t r = 0; r < rows.size(); ++r) counts[r] = rows[r] * columns;
      std::partial_sum(counts.begin(), counts.end() - 1, displs.begin() + 1);
      std::vector<double> receive(rank == 0 ? total * static_cast<std::size_t>(columns) : 0);
      MPI_Gatherv(send.data(), n * columns, MPI_DOUBLE, receive.data(), counts.data(), displs.data(), MPI_DOUBLE, 0,
                  comm);
      const std::size_t width = static_cast<std::size_t>(columns);
      for (std::size_t k = 0; k < receive.size() / width; ++k)
        for (int c = 0; c < columns; ++c) put(k, c, receive[k * width + static_cast<std::size_t>(c)]);
    };
    const auto vectors = [&](const VectorView& view, std::vector<Vec3>& out) {
      const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), view);
      field(3, [&](int i, int c) { return host(i, c); }, [&](std::size_t k, int c, double v) { out[k][c] = v; });
    };
    const auto scalars = [&](const auto& view, auto& out) {
      const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), view);
      using T = typename std::decay_t<decltype(out)>::value_type;
      field(1, [&](int i, int) { return static_cast<double>(host(i)); },
            [&](std::size_t k, int, double v) { out[k] = static_cast<T>(v); });
    };
    vectors(owned.position, gathered.position);
    vectors(owned.velocity, gathered.velocity);
    vectors(owned.angular_velocity, gathered.angular_velocity);
    vectors(owned.force, gathered.force);
    vectors(owned.torque, gathered.torque);
    scalars(owned.radius, gathered.radius);
    scalars(owned.mass, gathered.mass);
    scalars(owned.inertia, gathered.inertia);
    scalars(owned.id, gathered.id);  // global ids below 2^53: exact as doubles, as in pack()
    scalars(owned.level, gathered.level);
    scalars(owned.flags, gathered.flags);
    if (rank != 0) return HostParticles{};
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
