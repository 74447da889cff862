#!/usr/bin/env bash
# Neighbor-search benchmark, polydem against Debian's LAMMPS on the same packings (issue 4).
#
#   perf/run_neighbor_bench.sh [BUILD_DIR] [N] [RATIOS] [PSDS]
#   (defaults: build 100000 1.2,2,5,10,20,50,100 log,linear)
#
# 1. BUILD_DIR/perf/neighbor_bench times bin and multi (1-4 levels, automatic) and writes each
#    packing as a LAMMPS data file;
# 2. LAMMPS (lmp, LMP_RANKS MPI ranks, default 2) reads each file and rebuilds its lists every step for
#    LMP_STEPS steps with `neighbor SKIN bin` and `neighbor SKIN multi` (2 and 3 log-spaced
#    collections, comm_modify mode multi reduce/multi); the Neigh row of its timing breakdown
#    divided by the number of builds is its build time.
# Output in OUT_DIR (default perf/out/neighbor): polydem.csv, lammps.csv, logs.
# Env: OMP_NUM_THREADS (default 2), LMP_RANKS (default 2), LMP_STEPS (default 5), LMP_TIMEOUT seconds
#      per run (default 600), LMP_VARIANTS (default "bin multi2 multi3"),
#      SKIP_POLYDEM=1 to rerun only the LAMMPS part on the data files listed in OUT_DIR/polydem.txt,
#      NB_METHODS (comma-separated, neighbor_bench --methods) for other polydem methods.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
n=${2:-100000}
ratios=${3:-1.2,2,5,10,20,50,100}
psds=${4:-log,linear}
out=${OUT_DIR:-$here/out/neighbor}
steps=${LMP_STEPS:-5}
timeout_s=${LMP_TIMEOUT:-600}
lmp_ranks=${LMP_RANKS:-2}
variants=${LMP_VARIANTS:-"bin multi2 multi3"}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} OMP_PROC_BIND=false
mkdir -p "$out/data"
command -v lmp >/dev/null || { echo "lmp not found: apt-get install lammps" >&2; exit 1; }

if [[ ${SKIP_POLYDEM:-0} != 1 ]]; then
  echo "== polydem ($OMP_NUM_THREADS OpenMP threads)"
  "$build/perf/neighbor_bench" --n "$n" --ratios "$ratios" --psd "$psds" --csv "$out/polydem.csv" \
    ${NB_METHODS:+--methods "$NB_METHODS"} --write-data "$out/data" | tee "$out/polydem.txt"
fi

echo "== LAMMPS (lmp, $lmp_ranks MPI rank(s), $steps builds per run; version in the first line of each log)"
echo "variant,psd,size_ratio,n,neigh_seconds_per_build,builds" > "$out/lammps.csv"
printf "%-10s %-6s %6s %8s %16s\n" variant psd ratio n "neigh/build (s)"
grep '^# data ' "$out/polydem.txt" | while read -r _ _ file _ d_min _ skin _ phi; do
  base=$(basename "$file" .data)
  psd=${base%%_*}; ratio=${base#*_ratio}; ratio=${ratio%%_n*}
  d_max=1e-3
  for variant in $variants; do
    input="$out/$base.$variant.in"
    {
      echo "units si"
      echo "atom_style sphere"
      echo "boundary p p p"
      echo "comm_modify vel yes"
      echo "read_data $file"
      echo "pair_style granular"
      echo "pair_coeff * * hertz/material 6.96e10 0.5 0.2 tangential mindlin NULL 1.0 0.3 damping tsuji"
      case $variant in
        bin) echo "neighbor $skin bin"
             echo "neigh_modify every 1 delay 0 check no one 50000 page 1000000" ;;
        multi*) k=${variant#multi}
             # k log-spaced collections by diameter between d_min and d_max (upper bounds).
             bounds=$(python3 -c "import sys; a,b,k=float(sys.argv[1]),float(sys.argv[2]),int(sys.argv[3]); print(' '.join('%.9g'%(a*(b/a)**((i+1)/k)*(1.0001 if i==k-1 else 1)) for i in range(k)))" "$d_min" "$d_max" "$k")
             echo "neighbor $skin multi"
             echo "neigh_modify every 1 delay 0 check no one 50000 page 1000000 collection/interval $k $bounds"
             echo "comm_modify mode multi reduce/multi" ;;
      esac
      echo "timestep 1e-12"
      echo "thermo $steps"
      echo "run $steps"
    } > "$input"
    log="$out/$base.$variant.log"
    if timeout "$timeout_s" mpirun --allow-run-as-root --oversubscribe -np "$lmp_ranks" lmp -in "$input" -log "$log" \
         -screen none </dev/null >/dev/null 2>&1; then
      neigh=$(awk '/^Neigh +\|/ {print $5}' "$log")
      builds=$(awk '/^Neighbor list builds/ {print $5}' "$log")
      per=$(python3 -c "print('%.5g' % ($neigh / max(1, $builds)))")
    else
      per=failed builds=0
    fi
    printf "%-10s %-6s %6s %8s %16s\n" "$variant" "$psd" "$ratio" "$n" "$per"
    echo "$variant,$psd,$ratio,$n,$per,$builds" >> "$out/lammps.csv"
  done
done
