#pragma once
//! Sums and maxima over the ranks of a simulation, for measures made of per-rank partial sums
//! (stress, energies, contact statistics). MPI_COMM_NULL: this process alone, nothing to do.
#include <mpi.h>

#include <type_traits>

namespace polydem::app {

//! Element-wise sum over ranks of a plain struct of doubles (or a double).
template <class PlainDoubles>
void sum_over_ranks(MPI_Comm comm, PlainDoubles& value) {
  static_assert(std::is_trivially_copyable<PlainDoubles>::value && sizeof(PlainDoubles) % sizeof(double) == 0,
                "sum_over_ranks: a struct of doubles only");
  if (comm == MPI_COMM_NULL) return;
  MPI_Allreduce(MPI_IN_PLACE, reinterpret_cast<double*>(&value), static_cast<int>(sizeof(PlainDoubles) / sizeof(double)),
                MPI_DOUBLE, MPI_SUM, comm);
}

inline double max_over_ranks(MPI_Comm comm, double value) {
  if (comm != MPI_COMM_NULL) MPI_Allreduce(MPI_IN_PLACE, &value, 1, MPI_DOUBLE, MPI_MAX, comm);
  return value;
}

inline bool any_rank(MPI_Comm comm, bool value) {
  if (comm == MPI_COMM_NULL) return value;
  int mine = value ? 1 : 0, any = 0;
  MPI_Allreduce(&mine, &any, 1, MPI_INT, MPI_MAX, comm);
  return any != 0;
}

inline int ranks_of(MPI_Comm comm) {
  int n = 1;
  if (comm != MPI_COMM_NULL) MPI_Comm_size(comm, &n);
  return n;
}

}  // namespace polydem::app
