#pragma once
//! Cell grids of the size levels, and the binning of particles into them.
//!
//! Every level has a regular grid over the region searched (today the periodic box; with MPI it
//! will be a rank's sub-domain plus its ghost layer, which is why the geometry is stored apart
//! from the box). Its cells are at least the level's largest interaction size divided by the
//! level's subdivision (1, or 2 for sub-cells: half-size cells and a stencil two cells deep,
//! which scans about half the volume of the 3 x 3 x 3 stencil of full cells).
//!
//! Binning is one parallel counting sort over all levels at once into "buckets":
//!  - dense level: its full cell array is small (at most kDenseCellsPerParticle cells per
//!    particle of the level), so a bucket is a cell;
//!  - hashed level: only occupied cells exist, through a hash table of 2^k >= 2 x (particles of
//!    the level) buckets, bucket = cell key mod 2^k (the low bits: neighbouring cells along x
//!    land in neighbouring buckets, which keeps the slot order spatially local). A bucket may hold
//!    several cells; lookups compare the stored cell key.
//! Either way memory is O(N), whatever the size ratio: the smallest level of a size ratio 100
//! sample never gets a dense grid over the whole box.
//!
//! After binning, slot k holds particle slot_particle(k). Slots are ordered by level, bucket,
//! cell key, then particle index, so the order is deterministic even though the fill uses atomics.
#include <cstddef>

#include "core/box.hpp"
#include "core/particles.hpp"
#include "neighbor/size_levels.hpp"

namespace polydem::neighbor {

//! Dense cell arrays are used while they have at most this many cells per particle of the level.
constexpr long long kDenseCellsPerParticle = 4;
//! Most cells per interaction size (offsets -kMaxSubdivision .. kMaxSubdivision in the stencil).
constexpr int kMaxSubdivision = 2;
//! A level gets sub-cells (subdivision 2, automatic choice) when it holds at least this many
//! particles per full-size cell: sparser levels have few candidates per cell to save, and the
//! sub-cells' extra stencil rows would cost more than they save.
constexpr double kSubCellMinParticlesPerCell = 8.0;
//! Sub-cell grids stay dense: at most this many sub-cells per particle of the level.
constexpr long long kDenseSubCellsPerParticle = 8;

//! Geometry and bucket range of one level's grid: plain data, passed to kernels by value.
struct GridGeometry {
  Vec3 origin{{0.0, 0.0, 0.0}};
  Vec3 cell_length{{1.0, 1.0, 1.0}};
  Vec3 inverse_cell_length{{1.0, 1.0, 1.0}};  //!< multiplications instead of divisions in kernels
  Kokkos::Array<int, 3> cells{{1, 1, 1}};
  double max_radius = 0.0;      //!< largest radius at this level (for the per-level reach)
  int particles = 0;
  int dense = 1;                //!< 1: bucket = cell; 0: hashed occupied cells
  int sub = 1;                  //!< cells per interaction size: the stencil reaches sub cells each way
  long long bucket_offset = 0;  //!< first bucket of this level in the global bucket array
  long long buckets = 0;        //!< dense: cell count; hashed: table size (a power of two)

  //! Cell coordinate along d of a wrapped coordinate (clamped: rounding can put x at the edge).
  KOKKOS_INLINE_FUNCTION int coordinate(double x, int d) const {
    const int c = static_cast<int>(math::floor((x - origin[d]) * inverse_cell_length[d]));
    return c < 0 ? 0 : (c >= cells[d] ? cells[d] - 1 : c);
  }
  //! Linear cell key, x fastest; coordinates already periodic-wrapped into [0, cells).
  KOKKOS_INLINE_FUNCTION long long key(int cx, int cy, int cz) const {
    return (static_cast<long long>(cz) * cells[1] + cy) * cells[0] + cx;
  }
  //! Global bucket of a cell key.
  KOKKOS_INLINE_FUNCTION long long bucket(long long cell_key) const {
    return bucket_offset + (dense ? cell_key : (cell_key & (buckets - 1)));
  }
};

//! All levels' grids.
struct LevelGrids {
  Kokkos::Array<GridGeometry, kMaxLevels> level;
  int count = 0;
  long long total_buckets = 0;
};

//! The particles sorted into buckets (see the header comment), plus the per-particle scratch
//! of the sort, kept between builds to avoid reallocating.
struct CellBins {
  Kokkos::View<int*, MemSpace> bucket_start;  //!< total_buckets + 1: slots of bucket b
  //! Largest radius in bucket b, rounded up to a float (-1 when empty): a probe skips a cell
  //! farther than r_i + bucket_radius + skin, which for the coarse levels of a wide PSD (most
  //! particles near the level's lower bound) is well inside the level's reach r_i + R_L + skin.
  Kokkos::View<float*, MemSpace> bucket_radius;
  Kokkos::View<int*, MemSpace> slot_particle;  //!< particle index held by slot k
  Kokkos::View<long long*, MemSpace> slot_key; //!< cell key of slot k in its level's grid
  Kokkos::View<int*, MemSpace> slot_level;
  VectorView slot_position;                    //!< wrapped into the box
  ScalarView slot_radius;
  // Per particle (by particle index):
  Kokkos::View<int*, MemSpace> particle_level;
  Kokkos::View<long long*, MemSpace> particle_key;
  Kokkos::View<int*, MemSpace> particle_bucket;

  std::size_t memory_bytes() const;
};

//! Assigns levels, lays out each level's grid over `box` (cells no smaller than the level's
//! largest 2 r + skin over its subdivision) and bins the particles. Levels with no particle keep
//! an empty grid. subdivision: as LevelSpec::subdivision (0 automatic, 1 or 2).
void bin_particles(const Particles& particles, const PeriodicBox& box, double skin,
                   const SizeLevels& levels, int subdivision, LevelGrids& grids, CellBins& bins);

//! Bytes a View holds (its span), for the memory reports.
template <class View>
std::size_t bytes_of(const View& view) {
  return view.span() * sizeof(typename View::value_type);
}

//! counts(b) becomes counts(0) + ... + counts(b) (bucket ends of a counting sort).
void inclusive_scan_in_place(const Kokkos::View<int*, MemSpace>& counts);

//! One row per level for reports.
std::vector<LevelSummary> summarize(const SizeLevels& levels, const LevelGrids& grids);

}  // namespace polydem::neighbor
