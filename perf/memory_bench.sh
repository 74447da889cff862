#!/usr/bin/env bash
# Peak memory per particle (issue 21, item 4): polydem and Debian's LAMMPS on the same file.
#
#   perf/memory_bench.sh [BUILD_DIR] [OUT_DIR]
#
# The packing: perf/data/A10.n2000.data (A10, size ratio 10) tiled TILES times (default 10 10 5:
# N = 1e6) with its atoms shuffled (tile_data.py --shuffle 3: the unordered order of a file another
# code wrote). Each polydem run reads it, runs STEPS steps (default 10) of the plain run stage under
# a slow constant-volume deformation and writes a checkpoint at the last step and final.data;
# its peak is the process's high-water mark (getrusage), which polydem prints as its `memory:` line,
# so the file's reading, the first neighbor build, the checkpoint and final.data are all in it.
# Layouts: 1 x 1, 1 x 2 threads, 2 ranks x 1; a restart from the 1 x 1 checkpoint (1 x 1); and a
# generated sample (series B, size ratio 10, N particles at solid fraction 0.2, the paper's B10
# cloud; 20 steps and a checkpoint). LAMMPS (LMP=1, the default): the same file, Hertz-Mindlin with
# history, `neighbor multi` with 3 collections, STEPS steps and write_restart, on 1 and 2 ranks; its
# peak from GNU time (the largest rank's resident set). Prints a table; writes OUT_DIR/memory.csv
# (code,case,ranks,threads,particles,peak_rank_bytes,peak_total_bytes,bytes_per_particle,
# node_peak_bytes). On 2 ranks the ranks need not peak at once: node_peak_bytes is the largest
# sum of both ranks' resident sets over time (perf/rss_sampler.py, every 20 ms), for both codes;
# peak_total_bytes is polydem's sum of the ranks' own marks (an upper bound of it) and LAMMPS's
# largest rank times 2.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=$(cd "${1:-$here/../build}" && pwd)
out=${2:-$here/out/memory}
tiles=${TILES:-"10 10 5"}
steps=${STEPS:-10}
lmp_too=${LMP:-1}
exe=$build/polydem
py=/usr/bin/python3; [ -x "$py" ] || py=python3
mpi=(mpirun --allow-run-as-root --oversubscribe)
[ -x "$exe" ] || { echo "no $exe: build polydem first" >&2; exit 1; }
mkdir -p "$out"
cd "$out"
data=$out/A10.tiled.shuffled.data
# shellcheck disable=SC2086
"$py" "$here/tile_data.py" "$here/data/A10.n2000.data" "$data" $tiles --shuffle 3
n=$(awk '/ atoms$/ {print $1; exit}' "$data")
read -r d_min d_max < <("$py" -c "
import sys
d=[float(l.split()[2]) for l in open(sys.argv[1]).read().split('Atoms # sphere')[1].split('Velocities')[0].strip().splitlines()]
print(min(d), max(d))" "$data")
rate=$("$py" -c "print('%.9g' % (1e-2 / $d_max / (2650 / 1e5) ** 0.5))")
half=$("$py" -c "print('%.9g' % (0.5 * $rate))")
material='[material]
shear_modulus = 29e9
poisson_ratio = 0.2
density = 2650.0
friction = 0.3
restitution = 0.5'
cat > file.toml <<DECK
[run]
timestep = "auto"
$material
[sample]
file = "$data"
[neighbor]
method = "multi"
skin = 0.2
[[stage]]
type = "run"
steps = $steps
strain_rate = [$half, $half, -$rate]
[output]
thermo = $steps
checkpoint = $steps
DECK
cat > generated.toml <<DECK
[run]
timestep = "auto"
$material
[sample]
psd = "linear"
size_ratio = 10
d_max = 1.0e-3
particles = $n
seed = 1
solid_fraction = 0.2
[neighbor]
method = "multi"
skin = 0.2
[[stage]]
type = "run"
steps = 20
[output]
thermo = 20
checkpoint = 20
DECK

echo "code,case,ranks,threads,particles,peak_rank_bytes,peak_total_bytes,bytes_per_particle,node_peak_bytes" > memory.csv
# The node's peak of a multi-rank run: perf/rss_sampler.py over the processes named $1 whose
# command line holds $2, while the rest of the arguments run.
sampled() {  # name match command...
  local name=$1 match=$2; shift 2
  "$py" "$here/rss_sampler.py" "$name" "$match" "$out/node_peak.txt" 0.02 &
  local sampler=$!
  sleep 0.3
  local status=0
  "$@" || status=$?
  kill "$sampler"; wait "$sampler" || true
  return $status
}
node_peak() { sed -n 's/.*peak_sum_bytes=\([0-9]*\).*/\1/p' "$out/node_peak.txt" 2>/dev/null; }
polydem_row() {  # case ranks threads log node_peak
  local line; line=$(grep -m1 '  memory:' "$4") || { echo "polydem $1: no memory line (see $4)" >&2; exit 1; }
  get() { echo "$line" | tr ' ' '\n' | awk -F= -v k="$1" '$1 == k {print $2}'; }
  echo "polydem,$1,$2,$3,$n,$(get peak_rank_bytes),$(get peak_total_bytes),$(get bytes_per_particle),${5:-}" >> memory.csv
}
run_polydem() {  # case ranks threads deck [args...]
  local case=$1 ranks=$2 threads=$3 deck=$4; shift 4
  local log=$out/polydem.$case.$ranks.$threads.log node=""
  if [ "$ranks" = 1 ]; then
    "$exe" "$deck" --threads "$threads" "$@" > "$log" 2>&1
  else
    rm -f "$out/node_peak.txt"
    OMP_NUM_THREADS=$threads sampled polydem "$out/$deck" "${mpi[@]}" -np "$ranks" "$exe" "$out/$deck" \
      --threads "$threads" "$@" > "$log" 2>&1
    node=$(node_peak)
  fi
  polydem_row "$case" "$ranks" "$threads" "$log" "$node"
}
run_polydem file 1 1 file.toml --overwrite --set output.directory='"run_1x1"'
run_polydem file 1 2 file.toml --overwrite --set output.directory='"run_1x2"'
run_polydem file 2 1 file.toml --overwrite --set output.directory='"run_2x1"'
ckpt=$(cat run_1x1/latest)
run_polydem restart 1 1 file.toml --restart "run_1x1/$ckpt" --set stage.1.steps=$((2 * steps)) \
  --set output.directory='"run_1x1"'
run_polydem generated 1 1 generated.toml --overwrite --set output.directory='"run_generated"'

if [ "$lmp_too" = 1 ] && command -v lmp > /dev/null; then
  bounds=$("$py" -c "a,b=$d_min,$d_max; print(' '.join('%.9g'%(a*(b/a)**((i+1)/3)*(1.0001 if i==2 else 1)) for i in range(3)))")
  skin=$("$py" -c "print('%.9g' % (0.2 * $d_min))")
  cat > lammps.in <<LMP
units si
atom_style sphere
boundary p p p
newton on
comm_modify vel yes
read_data $data
pair_style granular
pair_coeff * * hertz/material 6.96e10 0.5 0.2 tangential mindlin NULL 0.0 0.3 damping tsuji
neighbor $skin multi
neigh_modify delay 0 every 1 check yes one 20000 page 200000 collection/interval 3 $bounds
comm_modify mode multi reduce/multi
fix 1 all nve/sphere
fix 2 all deform 1 x erate $half y erate $half z erate -$rate remap x
timestep 1e-9
thermo $steps
run $steps
write_restart lammps.restart
LMP
  for np in 1 2; do
    rm -f "$out/node_peak.txt"
    sampled lmp "$out/lammps.in" /usr/bin/time -f "%M" -o "lammps.np$np.maxrss" "${mpi[@]}" -np "$np" \
      lmp -in "$out/lammps.in" -log "lammps.np$np.log" -screen none < /dev/null > /dev/null 2>&1
    # GNU time on mpirun: the largest resident set among the processes it waited for (a rank).
    kib=$(cat "lammps.np$np.maxrss")
    node=""; [ "$np" = 1 ] || node=$(node_peak)
    "$py" -c "b=$kib*1024; print('lammps,file,$np,1,$n,%.6g,%.6g,%.6g,$node' % (b, b*$np, b*$np/$n))" >> memory.csv
  done
  rm -f lammps.restart
fi
rm -f run_*/checkpoint_*.h5 run_*/final.data run_*/initial.data

"$py" - memory.csv <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("| code | case | ranks x threads | N | peak, largest rank (MB) | peak, all ranks (MB) | bytes per particle | node peak, sampled (bytes per particle) |")
print("|---|---|---|---|---|---|---|---|")
for r in rows:
    node = "%.0f" % (float(r["node_peak_bytes"]) / float(r["particles"])) if r["node_peak_bytes"] else "-"
    print("| %s | %s | %s x %s | %s | %.0f | %.0f | %.0f | %s |" % (r["code"], r["case"], r["ranks"], r["threads"], r["particles"],
          float(r["peak_rank_bytes"]) / 1e6, float(r["peak_total_bytes"]) / 1e6, float(r["bytes_per_particle"]), node))
PY
