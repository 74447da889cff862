#include "comm/ghost_exchange.hpp"

#include "core/fenced_clock.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace polydem::comm {

namespace {

//! Doubles per particle in a migration or border message: x, v, ω, r, m, I, id, level, flags
//! (ids travel as doubles: exact below 2^53).
constexpr int kParticleValues = 15;
constexpr int kForwardValues = 9;   //!< x, v, ω
constexpr int kReverseValues = 6;   //!< force, torque
constexpr int kRecordValues = 5;    //!< carrier's place in the message, partner id, value

using Buffer = Kokkos::View<double*, MemSpace>;

KOKKOS_INLINE_FUNCTION double fraction(const PeriodicBox& box, double x, int d) {
  double s = (x - box.lo[d]) / box.length[d];
  s -= math::floor(s);
  return s;
}
//! Signed periodic distance a − b between fractions, in [−0.5, 0.5).
KOKKOS_INLINE_FUNCTION double fraction_delta(double a, double b) {
  const double delta = a - b;
  return delta - math::floor(delta + 0.5);
}

//! Indices i in [0, n) with flag(i) == wanted, in index order; position(i) their rank in it.
IntView select(const IntView& flag, int n, int wanted, const IntView& position, int& count) {
  count = 0;
  Kokkos::parallel_scan(
      "comm::select_count", Kokkos::RangePolicy<ExecSpace>(0, n),
      KOKKOS_LAMBDA(const int i, int& running, const bool final) {
        if (flag(i) == wanted) {
          if (final) position(i) = running;
          ++running;
        }
      },
      count);
  IntView index(Kokkos::ViewAllocateWithoutInitializing("comm::send_index"), count);
  Kokkos::parallel_for(
      "comm::select_fill", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(const int i) {
        if (flag(i) == wanted) index(position(i)) = i;
      });
  return index;
}

void pack_particles(const Particles& p, const IntView& index, int count, const Buffer& buffer) {
  const Particles src = p;
  Kokkos::parallel_for(
      "comm::pack_particles", Kokkos::RangePolicy<ExecSpace>(0, count), KOKKOS_LAMBDA(const int k) {
        const int i = index(k);
        double* b = &buffer(kParticleValues * k);
        for (int d = 0; d < 3; ++d) {
          b[d] = src.position(i, d);
          b[3 + d] = src.velocity(i, d);
          b[6 + d] = src.angular_velocity(i, d);
        }
        b[9] = src.radius(i);
        b[10] = src.mass(i);
        b[11] = src.inertia(i);
        b[12] = static_cast<double>(src.id(i));
        b[13] = src.level(i);
        b[14] = src.flags(i);
      });
}

void unpack_particles(Particles& p, int first, int count, const Buffer& buffer) {
  const Particles dst = p;
  Kokkos::parallel_for(
      "comm::unpack_particles", Kokkos::RangePolicy<ExecSpace>(0, count), KOKKOS_LAMBDA(const int k) {
        const int i = first + k;
        const double* b = &buffer(kParticleValues * k);
        for (int d = 0; d < 3; ++d) {
          dst.position(i, d) = b[d];
          dst.velocity(i, d) = b[3 + d];
          dst.angular_velocity(i, d) = b[6 + d];
          dst.force(i, d) = 0.0;
          dst.torque(i, d) = 0.0;
        }
        dst.radius(i) = b[9];
        dst.mass(i) = b[10];
        dst.inertia(i) = b[11];
        dst.id(i) = static_cast<GlobalId>(b[12]);
        dst.level(i) = static_cast<int>(b[13]);
        dst.flags(i) = static_cast<int>(b[14]);
      });
}

}  // namespace

HaloTable make_halo_table(MPI_Comm comm, const Particles& particles, double skin, int levels, HaloMode mode) {
  auto [r_min, r_max] = radius_range(particles, particles.size());
  MPI_Allreduce(MPI_IN_PLACE, &r_min, 1, MPI_DOUBLE, MPI_MIN, comm);
  MPI_Allreduce(MPI_IN_PLACE, &r_max, 1, MPI_DOUBLE, MPI_MAX, comm);
  HaloTable table;
  table.mode = mode;
  if (r_max < r_min) {  // no particle anywhere
    table.levels = 1;
    table.level_halo[0] = skin;
    return table;
  }
  const double s_min = 2.0 * r_min + skin, s_max = 2.0 * r_max + skin;
  // Automatic: one level per doubling of the cut-off range, as the search's own choice starts from.
  if (levels <= 0) levels = 1 + static_cast<int>(std::floor(std::log2(s_max / s_min)));
  table.levels = std::max(1, std::min(levels, kMaxHaloLevels));
  for (int L = 0; L < table.levels; ++L)
    table.level_halo[L] = s_min * std::pow(s_max / s_min, static_cast<double>(L + 1) / table.levels);
  table.level_halo[table.levels - 1] = s_max;  // exact: the largest particle's cut-off
  return table;
}

GhostExchange::GhostExchange(Decomposition decomposition, bool gpu_aware)
    : decomposition_(std::move(decomposition)),
      host_staged_(!Kokkos::SpaceAccessibility<Kokkos::HostSpace, MemSpace>::accessible && !gpu_aware) {}

void GhostExchange::set_halos(const HaloTable& halos, double skin) {
  halos_ = halos;
  skin_ = skin;
}

void GhostExchange::sendrecv_known(int to, int from, const Buffer& send, int send_values, const Buffer& receive,
                                   int receive_values, int tag) {
  MPI_Comm comm = decomposition_.comm();
  Kokkos::fence();
  if (!host_staged_) {
    MPI_Sendrecv(send.data(), send_values, MPI_DOUBLE, to, tag, receive.data(), receive_values, MPI_DOUBLE, from,
                 tag, comm, MPI_STATUS_IGNORE);
    return;
  }
  // Host-staged: only the used part of each buffer crosses the bus.
  ++stats_.staged_messages;
  if (static_cast<int>(host_send_.extent(0)) < send_values)
    host_send_ = Kokkos::View<double*, HostSpace>(Kokkos::ViewAllocateWithoutInitializing("comm::host_send"), send_values);
  if (static_cast<int>(host_receive_.extent(0)) < receive_values)
    host_receive_ =
        Kokkos::View<double*, HostSpace>(Kokkos::ViewAllocateWithoutInitializing("comm::host_receive"), receive_values);
  const auto host_send = Kokkos::subview(host_send_, std::make_pair(0, send_values));
  const auto host_receive = Kokkos::subview(host_receive_, std::make_pair(0, receive_values));
  Kokkos::deep_copy(host_send, Kokkos::subview(send, std::make_pair(0, send_values)));
  MPI_Sendrecv(host_send.data(), send_values, MPI_DOUBLE, to, tag, host_receive.data(), receive_values, MPI_DOUBLE,
               from, tag, comm, MPI_STATUS_IGNORE);
  Kokkos::deep_copy(Kokkos::subview(receive, std::make_pair(0, receive_values)), host_receive);
}

int GhostExchange::sendrecv(int to, int from, const Buffer& send, int send_values, Buffer& receive, int tag) {
  int receive_values = 0;
  MPI_Sendrecv(&send_values, 1, MPI_INT, to, tag, &receive_values, 1, MPI_INT, from, tag, decomposition_.comm(),
               MPI_STATUS_IGNORE);
  if (static_cast<int>(receive.extent(0)) < receive_values)
    receive = Buffer(Kokkos::ViewAllocateWithoutInitializing("comm::receive"), receive_values);
  sendrecv_known(to, from, send, send_values, receive, receive_values, tag + 1);
  return receive_values;
}

void GhostExchange::migrate(Particles& particles, const PeriodicBox& box, PairRecords& records) {
  particles.resize_ghosts(0);
  stages_.clear();
  stats_.migrated_out = 0;
  stats_.migrations += 1;
  const Decomposition& dec = decomposition_;
  for (int d = 0; d < 3; ++d) {
    if (dec.grid()[d] == 1) continue;
    const int n = particles.size();
    const double lo = dec.lower_fraction(d), hi = dec.upper_fraction(d);
    const bool one_neighbor = dec.lower_neighbor(d) == dec.upper_neighbor(d);
    // 0: stays; 1: to the lower neighbour; 2: to the upper one.
    IntView destination("comm::destination", n);
    const VectorView x = particles.position;
    const PeriodicBox b = box;
    Kokkos::parallel_for(
        "comm::migration_destination", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(const int i) {
          const double s = fraction(b, x(i, d), d);
          if (s >= lo && s < hi) return;
          destination(i) = (one_neighbor || fraction_delta(s, lo) < 0.0) ? 1 : 2;
        });
    const int directions = one_neighbor ? 1 : 2;
    IntView position("comm::send_position", n);
    int sent = 0;
    Particles received_all[2];
    int received[2] = {0, 0};
    Buffer particle_in[2], record_in[2];
    int records_in[2] = {0, 0};
    for (int k = 1; k <= directions; ++k) {
      int count = 0;
      const IntView index = select(destination, n, k, position, count);
      sent += count;
      Buffer out(Kokkos::ViewAllocateWithoutInitializing("comm::migrate_out"), kParticleValues * count);
      pack_particles(particles, index, count, out);
      // The records whose carrier leaves in this direction, carrier given by its place in the message.
      const IntView carrier = records.carrier;
      const IdView partner = records.partner;
      const auto value = records.value;
      IntView record_flag("comm::record_flag", records.count);
      Kokkos::parallel_for(
          "comm::record_destination", Kokkos::RangePolicy<ExecSpace>(0, records.count),
          KOKKOS_LAMBDA(const int r) { record_flag(r) = destination(carrier(r)); });
      IntView record_position("comm::record_position", records.count);
      int record_count = 0;
      const IntView record_index = select(record_flag, records.count, k, record_position, record_count);
      Buffer record_out(Kokkos::ViewAllocateWithoutInitializing("comm::records_out"), kRecordValues * record_count);
      Kokkos::parallel_for(
          "comm::pack_records", Kokkos::RangePolicy<ExecSpace>(0, record_count), KOKKOS_LAMBDA(const int m) {
            const int r = record_index(m);
            record_out(kRecordValues * m) = position(carrier(r));
            record_out(kRecordValues * m + 1) = static_cast<double>(partner(r));
            for (int c = 0; c < 3; ++c) record_out(kRecordValues * m + 2 + c) = value(r, c);
          });
      const int to = k == 1 ? dec.lower_neighbor(d) : dec.upper_neighbor(d);
      const int from = k == 1 ? dec.upper_neighbor(d) : dec.lower_neighbor(d);
      received[k - 1] = sendrecv(to, from, out, kParticleValues * count, particle_in[k - 1], 100 + 10 * d + 2 * k) /
                        kParticleValues;
      records_in[k - 1] =
          sendrecv(to, from, record_out, kRecordValues * record_count, record_in[k - 1], 200 + 10 * d + 2 * k) /
          kRecordValues;
    }
    stats_.migrated_out += sent;

    // The new owned set: those that stay, in their order, then each direction's arrivals.
    IntView stay_position("comm::stay_position", n);
    int stays = 0;
    const IntView stay_index = select(destination, n, 0, stay_position, stays);
    const int total = stays + received[0] + received[1];
    Particles next(total);
    {
      const Particles src = particles, dst = next;
      Kokkos::parallel_for(
          "comm::keep_particles", Kokkos::RangePolicy<ExecSpace>(0, stays), KOKKOS_LAMBDA(const int k) {
            const int i = stay_index(k);
            for (int c = 0; c < 3; ++c) {
              dst.position(k, c) = src.position(i, c);
              dst.velocity(k, c) = src.velocity(i, c);
              dst.angular_velocity(k, c) = src.angular_velocity(i, c);
              dst.force(k, c) = src.force(i, c);
              dst.torque(k, c) = src.torque(i, c);
            }
            dst.radius(k) = src.radius(i);
            dst.mass(k) = src.mass(i);
            dst.inertia(k) = src.inertia(i);
            dst.id(k) = src.id(i);
            dst.level(k) = src.level(i);
            dst.flags(k) = src.flags(i);
          });
    }
    unpack_particles(next, stays, received[0], particle_in[0]);
    if (directions == 2) unpack_particles(next, stays + received[0], received[1], particle_in[1]);

    // Records: those of staying carriers, renumbered, then the arrivals'.
    IntView record_keep_flag("comm::record_keep", records.count);
    {
      const IntView carrier = records.carrier;
      Kokkos::parallel_for(
          "comm::record_stays", Kokkos::RangePolicy<ExecSpace>(0, records.count),
          KOKKOS_LAMBDA(const int r) { record_keep_flag(r) = destination(carrier(r)) == 0 ? 0 : 1; });
    }
    IntView record_keep_position("comm::record_keep_position", records.count);
    int kept = 0;
    const IntView record_keep = select(record_keep_flag, records.count, 0, record_keep_position, kept);
    PairRecords next_records(kept + records_in[0] + records_in[1]);
    {
      const IntView carrier = records.carrier, new_carrier = next_records.carrier;
      const IdView partner = records.partner, new_partner = next_records.partner;
      const auto value = records.value, new_value = next_records.value;
      Kokkos::parallel_for(
          "comm::keep_records", Kokkos::RangePolicy<ExecSpace>(0, kept), KOKKOS_LAMBDA(const int m) {
            const int r = record_keep(m);
            new_carrier(m) = stay_position(carrier(r));
            new_partner(m) = partner(r);
            for (int c = 0; c < 3; ++c) new_value(m, c) = value(r, c);
          });
      int record_base = kept, particle_base = stays;
      for (int k = 0; k < directions; ++k) {
        const Buffer in = record_in[k];
        const int base = record_base, offset = particle_base;
        Kokkos::parallel_for(
            "comm::unpack_records", Kokkos::RangePolicy<ExecSpace>(0, records_in[k]), KOKKOS_LAMBDA(const int m) {
              new_carrier(base + m) = offset + static_cast<int>(in(kRecordValues * m));
              new_partner(base + m) = static_cast<GlobalId>(in(kRecordValues * m + 1));
              for (int c = 0; c < 3; ++c) new_value(base + m, c) = in(kRecordValues * m + 2 + c);
            });
        record_base += records_in[k];
        particle_base += received[k];
      }
    }
    particles = next;
    records = next_records;
  }

  // Every owned particle must now be inside this subdomain (one hop per axis is all a particle
  // can need between rebuilds, since it moves less than half the skin).
  if (dec.ranks() > 1) {
    const VectorView x = particles.position;
    const PeriodicBox b = box;
    const Kokkos::Array<double, 3> lo{{dec.lower_fraction(0), dec.lower_fraction(1), dec.lower_fraction(2)}};
    const Kokkos::Array<double, 3> hi{{dec.upper_fraction(0), dec.upper_fraction(1), dec.upper_fraction(2)}};
    int outside = 0;
    Kokkos::parallel_reduce(
        "comm::check_owned", Kokkos::RangePolicy<ExecSpace>(0, particles.size()),
        KOKKOS_LAMBDA(const int i, int& n) {
          for (int d = 0; d < 3; ++d) {
            const double s = fraction(b, x(i, d), d);
            if (s < lo[d] || s >= hi[d]) {
              ++n;
              return;
            }
          }
        },
        outside);
    MPI_Allreduce(MPI_IN_PLACE, &outside, 1, MPI_INT, MPI_SUM, dec.comm());
    if (outside > 0) {
      std::ostringstream why;
      why << "ghost exchange: " << outside << " particle(s) moved farther than one subdomain between neighbor "
          << "rebuilds (" << dec.describe() << "); the time step is too large for the skin";
      throw std::runtime_error(why.str());
    }
  }
}

void GhostExchange::borders(Particles& particles, const PeriodicBox& box) {
  decomposition_.require_fits(box, halos_.largest());
  exchange_borders(particles, box, nullptr);
}

std::vector<std::vector<int>> GhostExchange::send_lists() const {
  std::vector<std::vector<int>> lists;
  for (const Stage& stage : stages_) {
    const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), stage.send_index);
    lists.emplace_back(host.data(), host.data() + stage.send_count);
  }
  return lists;
}

void GhostExchange::restore_borders(Particles& particles, const PeriodicBox& box,
                                    const std::vector<std::vector<int>>& lists) {
  int expected = 0;
  for (int d = 0; d < 3; ++d)
    if (decomposition_.grid()[d] > 1)
      expected += decomposition_.lower_neighbor(d) == decomposition_.upper_neighbor(d) ? 1 : 2;
  if (static_cast<int>(lists.size()) != expected)
    throw std::runtime_error("restart: the checkpoint holds " + std::to_string(lists.size()) +
                             " ghost send lists for this rank, its subdomain exchanges in " +
                             std::to_string(expected) + " stages (another decomposition?)");
  exchange_borders(particles, box, &lists);
}

void GhostExchange::exchange_borders(Particles& particles, const PeriodicBox& box,
                                     const std::vector<std::vector<int>>* given) {
  particles.resize_ghosts(0);
  stages_.clear();
  const Decomposition& dec = decomposition_;
  const HaloTable halos = halos_;
  const double skin = skin_;
  for (int d = 0; d < 3; ++d) {
    if (dec.grid()[d] == 1) continue;
    const int n = particles.with_ghosts();  // owned and the ghosts of earlier axes
    const double lo = dec.lower_fraction(d), hi = dec.upper_fraction(d);
    const double length = box.length[d];
    const bool one_neighbor = dec.lower_neighbor(d) == dec.upper_neighbor(d);
    const int directions = one_neighbor ? 1 : 2;
    // Bit 1: within its halo of the lower face; bit 2: of the upper face.
    IntView near("comm::near_face", given ? 0 : n);
    if (!given) {
      const VectorView x = particles.position;
      const ScalarView radius = particles.radius;
      const PeriodicBox b = box;
      Kokkos::parallel_for(
          "comm::border_select", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(const int i) {
            const double s = fraction(b, x(i, d), d);
            const double halo = halos.halo_of(radius(i), skin);
            int bits = 0;
            if (fraction_delta(s, lo) * length < halo) bits |= 1;
            if (fraction_delta(hi, s) * length < halo) bits |= 2;
            near(i) = one_neighbor ? (bits != 0 ? 1 : 0) : bits;
          });
    }
    for (int k = 1; k <= directions; ++k) {
      Stage stage;
      stage.dim = d;
      stage.send_to = k == 1 ? dec.lower_neighbor(d) : dec.upper_neighbor(d);
      stage.receive_from = k == 1 ? dec.upper_neighbor(d) : dec.lower_neighbor(d);
      if (given) {
        // A restart: the send list of the checkpointed run's last borders(), as it was.
        const std::vector<int>& list = (*given)[stages_.size()];
        for (int i : list)
          if (i < 0 || i >= n)
            throw std::runtime_error("restart: a ghost send list names entry " + std::to_string(i) + " of " +
                                     std::to_string(n));
        stage.send_count = static_cast<int>(list.size());
        stage.send_index = IntView(Kokkos::ViewAllocateWithoutInitializing("comm::send_index"), stage.send_count);
        const auto host = Kokkos::create_mirror_view(stage.send_index);
        std::copy(list.begin(), list.end(), host.data());
        Kokkos::deep_copy(stage.send_index, host);
      } else {
        IntView flag("comm::border_flag", n);
        const int bit = one_neighbor ? 1 : k;
        Kokkos::parallel_for(
            "comm::border_flag", Kokkos::RangePolicy<ExecSpace>(0, n),
            KOKKOS_LAMBDA(const int i) { flag(i) = (near(i) & bit) ? 1 : 0; });
        IntView position("comm::border_position", n);
        stage.send_index = select(flag, n, 1, position, stage.send_count);
      }
      Buffer out(Kokkos::ViewAllocateWithoutInitializing("comm::border_out"), kParticleValues * stage.send_count);
      pack_particles(particles, stage.send_index, stage.send_count, out);
      Buffer in;
      stage.count = sendrecv(stage.send_to, stage.receive_from, out, kParticleValues * stage.send_count, in,
                             300 + 10 * d + 2 * k) /
                    kParticleValues;
      stage.first = particles.with_ghosts();
      particles.resize_ghosts(particles.ghosts() + stage.count);
      unpack_particles(particles, stage.first, stage.count, in);
      stage.send_buffer = Buffer("comm::forward_send", kForwardValues * stage.send_count);
      stage.receive_buffer = Buffer("comm::forward_receive", kForwardValues * stage.count);
      stages_.push_back(stage);
    }
  }
  stats_.ghosts = particles.ghosts();
  stats_.stages = static_cast<int>(stages_.size());
  stats_.forward_bytes = 0;
  for (const Stage& s : stages_) stats_.forward_bytes += static_cast<long long>(s.send_count) * kForwardValues * 8;
}

void GhostExchange::forward(Particles& particles) {
  const Particles p = particles;
  FencedClock clock;
  for (std::size_t k = 0; k < stages_.size(); ++k) {
    const Stage& stage = stages_[k];
    const IntView index = stage.send_index;
    const Buffer out = stage.send_buffer, in = stage.receive_buffer;
    Kokkos::parallel_for(
        "comm::forward_pack", Kokkos::RangePolicy<ExecSpace>(0, stage.send_count), KOKKOS_LAMBDA(const int m) {
          const int i = index(m);
          for (int d = 0; d < 3; ++d) {
            out(kForwardValues * m + d) = p.position(i, d);
            out(kForwardValues * m + 3 + d) = p.velocity(i, d);
            out(kForwardValues * m + 6 + d) = p.angular_velocity(i, d);
          }
        });
    stats_.pack_seconds += clock.lap();
    sendrecv_known(stage.send_to, stage.receive_from, out, kForwardValues * stage.send_count, in,
                   kForwardValues * stage.count, 400 + static_cast<int>(k));
    stats_.transfer_seconds += clock.lap();
    ++stats_.step_messages;
    stats_.step_bytes += 8LL * kForwardValues * stage.send_count;
    const int first = stage.first;
    Kokkos::parallel_for(
        "comm::forward_unpack", Kokkos::RangePolicy<ExecSpace>(0, stage.count), KOKKOS_LAMBDA(const int m) {
          for (int d = 0; d < 3; ++d) {
            p.position(first + m, d) = in(kForwardValues * m + d);
            p.velocity(first + m, d) = in(kForwardValues * m + 3 + d);
            p.angular_velocity(first + m, d) = in(kForwardValues * m + 6 + d);
          }
        });
    stats_.unpack_seconds += clock.lap();
  }
}

void GhostExchange::reverse_forces(Particles& particles) {
  const Particles p = particles;
  FencedClock clock;
  for (std::size_t k = stages_.size(); k-- > 0;) {
    const Stage& stage = stages_[k];
    const IntView index = stage.send_index;
    // Reverse direction: the ghosts' part goes back where they came from.
    const Buffer out = stage.receive_buffer, in = stage.send_buffer;
    const int first = stage.first;
    Kokkos::parallel_for(
        "comm::reverse_pack", Kokkos::RangePolicy<ExecSpace>(0, stage.count), KOKKOS_LAMBDA(const int m) {
          for (int d = 0; d < 3; ++d) {
            out(kReverseValues * m + d) = p.force(first + m, d);
            out(kReverseValues * m + 3 + d) = p.torque(first + m, d);
          }
        });
    stats_.pack_seconds += clock.lap();
    sendrecv_known(stage.receive_from, stage.send_to, out, kReverseValues * stage.count, in,
                   kReverseValues * stage.send_count, 500 + static_cast<int>(k));
    stats_.transfer_seconds += clock.lap();
    ++stats_.step_messages;
    stats_.step_bytes += 8LL * kReverseValues * stage.count;
    Kokkos::parallel_for(
        "comm::reverse_unpack", Kokkos::RangePolicy<ExecSpace>(0, stage.send_count), KOKKOS_LAMBDA(const int m) {
          const int i = index(m);  // once per stage: no two threads add into the same particle
          for (int d = 0; d < 3; ++d) {
            p.force(i, d) += in(kReverseValues * m + d);
            p.torque(i, d) += in(kReverseValues * m + 3 + d);
          }
        });
    stats_.unpack_seconds += clock.lap();
  }
}

void GhostExchange::reverse_sum(const IntView& values) {
  for (std::size_t k = stages_.size(); k-- > 0;) {
    const Stage& stage = stages_[k];
    const IntView index = stage.send_index;
    const Buffer out = stage.receive_buffer, in = stage.send_buffer;
    const int first = stage.first;
    Kokkos::parallel_for(
        "comm::reverse_sum_pack", Kokkos::RangePolicy<ExecSpace>(0, stage.count),
        KOKKOS_LAMBDA(const int m) { out(m) = values(first + m); });
    sendrecv_known(stage.receive_from, stage.send_to, out, stage.count, in, stage.send_count,
                   600 + static_cast<int>(k));
    Kokkos::parallel_for(
        "comm::reverse_sum_unpack", Kokkos::RangePolicy<ExecSpace>(0, stage.send_count),
        KOKKOS_LAMBDA(const int m) { values(index(m)) += static_cast<int>(in(m)); });
  }
}

}  // namespace polydem::comm
