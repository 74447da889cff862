#!/usr/bin/env bash
# Full-step throughput, polydem against Debian's LAMMPS on the same dense polydisperse packings
# (issue 9). Every case: one packing, the same time step, skin, deformation and number of steps
# in both codes, runs alternated (polydem 1 rank x T threads, polydem R ranks x 1 thread,
# LAMMPS multi and LAMMPS bin on R ranks; with SERIAL=1, the default, also both codes on one
# core: polydem 1 x 1 and LAMMPS multi and bin on 1 rank), REPEATS rounds; medians in the table.
# The one-core runs are the comparison that survives a shared machine: a 2-thread OpenMP barrier
# or a 2-rank message waits a whole scheduler slice whenever another process holds a core.
#
#   perf/step_bench.sh [BUILD_DIR] [OUT_DIR]
#
# 1. Packings: the paper deck of each case (inputs/paper/A1.2, A5, A10, A20, B10) prepared by
#    isotropic compression to p' = 100 kPa at mu = 0.15, mu -> 0.3 and equilibration at p', at
#    BASE_N particles (A20: 8000, the fewest whose box holds two cut-offs of its largest sphere),
#    with the settings of results/table1_preparation.md; reused from OUT_DIR/packings when there.
# 2. Tiled by its period (perf/tile_data.py) to about N = 1e5 (96,000: 2000 x 4x4x3, 8000 x 2x2x3).
# 3. Both codes run STEPS steps of Hertz-Mindlin with history (mu = 0.3, e = 0.5, no tangential
#    damping) under a slow constant-volume deformation (z shortening, x and y lengthening, at an
#    axial rate for I_dmax = RATE_I, 1e-2 by default) so that contacts evolve and lists are
#    rebuilt (both rebuild when a particle has moved half the skin); skin = 0.2 d_min; Delta t =
#    polydem's automatic step (0.1 sqrt(m_min / K_max)), handed to LAMMPS.
# 4. A case named PSD:RATIO:shuffled (default: log:10:shuffled) runs the same tiled packing with
#    its Atoms rows in a random order (tile_data.py --shuffle 7): the unordered input a file
#    written by another code gives (issue 21); its psd column reads e.g. "log+shuffled".
# 5. Triaxial stage (issue 24; cases in TRIAXIAL_CASES, default the paper samples A1.2, A5, A10):
#    polydem alone (LAMMPS 2021 has no constant-p' servo: fix deform/pressure came later) runs
#    the paper's shear stage on the same tiled packing, STEPS steps of constant-p' triaxial
#    compression (lateral servo, p' = 100 kPa) at I_dmax = TRIAXIAL_I (1e-3), at 1 x 1, 1 x T and
#    R x 1, method "triaxial" in the CSVs, beside the plain run stage's rows; the split adds the
#    servo's seconds (its commands: stress sums, rank reduction, control law; within "other").
# Writes OUT_DIR/step_bench.csv (code,method,psd,size_ratio,n,ranks,threads,steps,seconds,
# particle_steps_per_second; one row per run), OUT_DIR/step_split.csv (neighbor / force / comm /
# other seconds per run, polydem and LAMMPS, and servo for triaxial rows), the logs, and prints
# the tables of medians.
# Env: CASES (default "log:1.2 log:5 log:10 log:20 linear:10 log:10:shuffled"), STEPS (1000),
#      REPEATS (3), RANKS (2), THREADS (2), SERIAL (1), BASE_N (2000), RATE_I (1e-2),
#      TRIAXIAL_CASES ("log:1.2 log:5 log:10"; "" for none), TRIAXIAL_I (1e-3), LMP_TIMEOUT
#      (900 s per run).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/.." && pwd)
build=$(cd "${1:-$src/build}" && pwd)
out=${2:-$here/out/step}
cases=${CASES:-"log:1.2 log:5 log:10 log:20 linear:10 log:10:shuffled"}
triaxial_cases=${TRIAXIAL_CASES-"log:1.2 log:5 log:10"}
triaxial_i=${TRIAXIAL_I:-1e-3}
steps=${STEPS:-1000}
repeats=${REPEATS:-3}
ranks=${RANKS:-2}
threads=${THREADS:-2}
serial=${SERIAL:-1}
base_n=${BASE_N:-2000}
rate_i=${RATE_I:-1e-2}
timeout_s=${LMP_TIMEOUT:-900}
exe=$build/polydem
py=/usr/bin/python3; [ -x "$py" ] || py=python3
mpi=(mpirun --allow-run-as-root --oversubscribe)
command -v lmp >/dev/null || { echo "lmp not found: apt-get install lammps" >&2; exit 1; }
[ -x "$exe" ] || { echo "no $exe: build polydem first" >&2; exit 1; }
mkdir -p "$out/packings" "$out/runs"
export OMP_PROC_BIND=false

deck_of() {  # psd ratio -> paper deck name
  case "$1:$2" in
    log:1.2) echo A1.2 ;; log:2) echo A2 ;; log:3) echo A3 ;; log:5) echo A5 ;; log:10) echo A10 ;;
    log:20) echo A20 ;; linear:5) echo B5 ;; linear:10) echo B10 ;; linear:20) echo B20 ;;
    *) echo "no paper deck for $1 ratio $2" >&2; exit 1 ;;
  esac
}

echo "code,method,psd,size_ratio,n,ranks,threads,steps,seconds,particle_steps_per_second" > "$out/step_bench.csv"
echo "code,method,psd,size_ratio,n,ranks,threads,steps,seconds,neighbor,force,comm,other,rebuilds,servo" > "$out/step_split.csv"

for c in $cases; do
  IFS=: read -r psd ratio variant <<< "$c"
  deck=$(deck_of "$psd" "$ratio")
  case "${variant:-}" in
    "") shuffle=(); label=$psd; tag=$deck ;;
    shuffled) shuffle=(--shuffle 7); label=$psd+shuffled; tag=$deck.shuffled ;;
    *) echo "case $c: the variant after the ratio is 'shuffled' or nothing" >&2; exit 1 ;;
  esac
  n0=$base_n; tiles="4 4 3"
  if [ "$deck" = A20 ] || [ "$deck" = B20 ]; then n0=8000; tiles="2 2 3"; fi
  base=$out/packings/$deck.n$n0.data
  if [ ! -f "$base" ]; then
    echo "== preparing $deck at N = $n0 (isotropic compression, 1 thread)"
    "$exe" "$src/inputs/paper/$deck.toml" --set sample.particles=$n0 --set stage.1.max_inertial_number=0.1 \
      --set stage.1.settle_inertial_number=2e-3 --set output.directory="\"$out/packings/$deck.prep\"" \
      --overwrite --threads 1 > "$out/packings/$deck.prep.log"
    cp "$out/packings/$deck.prep/final.data" "$base.tmp" && mv "$base.tmp" "$base"
  fi
  data=$out/packings/$tag.tiled.data
  # shellcheck disable=SC2086
  "$py" "$here/tile_data.py" "$base" "$data" $tiles "${shuffle[@]}" > /dev/null
  n=$(awk '/ atoms$/ {print $1; exit}' "$data")
  d_minmax=$("$py" -c "
import sys
d=[float(l.split()[2]) for l in open(sys.argv[1]).read().split('Atoms # sphere')[1].split('Velocities')[0].strip().splitlines()]
print(min(d), max(d))" "$data")
  d_min=${d_minmax% *}; d_max=${d_minmax#* }
  skin=$("$py" -c "print('%.9g' % (0.2 * $d_min))")
  rate=$("$py" -c "print('%.9g' % ($rate_i / $d_max / (2650 / 1e5) ** 0.5))")
  half=$("$py" -c "print('%.9g' % (0.5 * $rate))")

  # polydem deck: the prepared packing, mu = 0.3, a run stage at constant volume.
  cat > "$out/runs/$tag.toml" <<DECK
[run]
timestep = "auto"
[material]
shear_modulus = 29e9
poisson_ratio = 0.2
density = 2650.0
friction = 0.3
restitution = 0.5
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
DECK
  # The same packing and material, sheared as the paper does (item 5 of the header).
  sed '/^\[\[stage\]\]/,$d' "$out/runs/$tag.toml" > "$out/runs/$tag.triaxial.toml"
  cat >> "$out/runs/$tag.triaxial.toml" <<DECK
[[stage]]
type = "triaxial"
pressure = 1.0e5
inertial_number = $triaxial_i
diameter = "dmax"
lateral = "constant_p"
axial_strain = 0.5
max_steps = $steps
[output]
thermo = $steps
DECK
  run_polydem() {  # method ranks threads tag  (method "triaxial": the shear deck, search multi)
    local dir=$out/runs/$tag.$4 log=$out/runs/$tag.$4.log deck_file=$out/runs/$tag.toml search=$1
    if [ "$1" = triaxial ]; then deck_file=$out/runs/$tag.triaxial.toml; search=multi; fi
    if [ "$2" = 1 ]; then
      "$exe" "$deck_file" --overwrite --set neighbor.method="\"$search\"" --set output.directory="\"$dir\"" --threads "$3" > "$log"
    else
      OMP_NUM_THREADS=$3 "${mpi[@]}" -np "$2" "$exe" "$deck_file" --overwrite --set neighbor.method="\"$search\"" \
        --set output.directory="\"$dir\"" --threads "$3" > "$log"
    fi
    local t; t=$(grep -m1 'timing:' "$log")
    local get; get() { echo "$t" | tr ' ' '\n' | awk -F= -v k="$1" '$1 == k {print $2}'; }
    local rebuilds; rebuilds=$(awk '/neighbor list rebuilds/ {print $4}' "$log")
    local servo; servo=$({ grep -m1 '  servo: servo=' "$log" || true; } | sed 's/.*servo=\([^ ]*\).*/\1/')
    echo "polydem,$1,$label,$ratio,$n,$2,$3,$steps,$(get seconds),$(get particle_steps_per_second)" >> "$out/step_bench.csv"
    echo "polydem,$1,$label,$ratio,$n,$2,$3,$steps,$(get seconds),$(get neighbor),$(get force),$(get comm),$(get other),$rebuilds,$servo" >> "$out/step_split.csv"
    if [ "$1" != triaxial ]; then dt=$(awk '/^done:/ {for (i = 1; i <= NF; ++i) if ($i == "dt") print $(i + 2)}' "$log"); fi
  }
  shear=0
  for tc in $triaxial_cases; do [ "$tc" = "$c" ] && shear=1; done
  run_lammps() {  # variant ranks
    local np=$2
    local input=$out/runs/$tag.lmp_$1.in log=$out/runs/$tag.lmp_$1.np$np.log
    {
      echo "units si"
      echo "atom_style sphere"
      echo "boundary p p p"
      echo "newton on"
      echo "comm_modify vel yes"
      echo "read_data $data"
      echo "pair_style granular"
      # E = 2 G (1 + nu); e = 0.5 (tsuji); x_gamma_t = 0 (polydem's tangential_damping = 0); mu = 0.3
      echo "pair_coeff * * hertz/material 6.96e10 0.5 0.2 tangential mindlin NULL 0.0 0.3 damping tsuji"
      case $1 in
        bin) echo "neighbor $skin bin"
             echo "neigh_modify delay 0 every 1 check yes one 20000 page 200000" ;;
        multi*) local k=${1#multi} bounds
             bounds=$("$py" -c "import sys; a,b,k=float(sys.argv[1]),float(sys.argv[2]),int(sys.argv[3]); print(' '.join('%.9g'%(a*(b/a)**((i+1)/k)*(1.0001 if i==k-1 else 1)) for i in range(k)))" "$d_min" "$d_max" "$k")
             echo "neighbor $skin multi"
             echo "neigh_modify delay 0 every 1 check yes one 20000 page 200000 collection/interval $k $bounds"
             echo "comm_modify mode multi reduce/multi" ;;
      esac
      echo "fix 1 all nve/sphere"
      echo "fix 2 all deform 1 x erate $half y erate $half z erate -$rate remap x"
      echo "timestep $dt"
      echo "thermo $steps"
      echo "run $steps"
    } > "$input"
    if timeout "$timeout_s" "${mpi[@]}" -np "$np" lmp -in "$input" -log "$log" -screen none </dev/null >/dev/null 2>&1; then
      local loop atoms secs
      loop=$(grep -m1 '^Loop time' "$log")
      secs=$(echo "$loop" | awk '{print $4}')
      atoms=$(echo "$loop" | awk '{print $(NF-1)}')
      local rate_ps; rate_ps=$("$py" -c "print('%.6g' % ($atoms * $steps / $secs))")
      echo "lammps,$1,$label,$ratio,$n,$np,1,$steps,$secs,$rate_ps" >> "$out/step_bench.csv"
      local row; row=$(awk '/^Pair +\|/ {p=$5} /^Neigh +\|/ {nb=$5} /^Comm +\|/ {c=$5} /^Modify +\|/ {m=$5} /^Other +\|/ {o=$5}
                             /^Output +\|/ {w=$5} /^Neighbor list builds/ {b=$5}
                             END {printf "%s,%s,%s,%s,%s", nb, p, c, m + o + w, b}' "$log")
      echo "lammps,$1,$label,$ratio,$n,$np,1,$steps,$secs,$row," >> "$out/step_split.csv"
    else
      echo "lammps,$1,$label,$ratio,$n,$np,1,$steps,failed,0" >> "$out/step_bench.csv"
      echo "  LAMMPS $1 failed or timed out: $log" >&2
    fi
  }
  k=2; awk -v r="$ratio" 'BEGIN {exit !(r >= 10)}' && k=3
  echo "== $deck ($label, ratio $ratio, N = $n, skin $skin m, axial rate $rate 1/s, $steps steps, $repeats rounds$([ $shear = 1 ] && echo ", with the triaxial stage at I_dmax = $triaxial_i"))"
  for r in $(seq 1 "$repeats"); do
    if [ "$serial" = 1 ]; then
      run_polydem multi 1 1 multi_1x1
      run_lammps "multi$k" 1
      run_lammps bin 1
    fi
    run_polydem multi 1 "$threads" "multi_1x$threads"
    run_polydem multi "$ranks" 1 "multi_${ranks}x1"
    run_lammps "multi$k" "$ranks"
    run_lammps bin "$ranks"
    if [ "$shear" = 1 ]; then
      [ "$serial" = 1 ] && run_polydem triaxial 1 1 triaxial_1x1
      run_polydem triaxial 1 "$threads" "triaxial_1x$threads"
      run_polydem triaxial "$ranks" 1 "triaxial_${ranks}x1"
    fi
    # Where the host put the two vCPUs moves within minutes, and two threads gain 1.7x or
    # nothing at N = 8000 with it (perf/RESULTS.md, session 11): each round says which it was.
    trip=$("$build/perf/core_to_core" --ping-pong 2>/dev/null | grep -o 'median [0-9]*' || echo "median ?")
    echo "   round $r done (dt = $dt s; CPU 0 <-> 1 round trip $trip ns)"
  done
done

"$py" - "$out/step_bench.csv" "$out/step_split.csv" <<'PY'
import csv, statistics, sys
every = [r for r in csv.DictReader(open(sys.argv[1])) if r["seconds"] != "failed"]
rows = [r for r in every if r["method"] != "triaxial"]
shear_rows = [r for r in every if r["method"] == "triaxial"]
every_split = list(csv.DictReader(open(sys.argv[2])))
split = [r for r in every_split if r["method"] != "triaxial"]
cases = sorted({(r["psd"], float(r["size_ratio"])) for r in rows}, key=lambda c: (c[0] != "log", c[1]))
print("\nparticle-steps per second, median of the rounds:")
print(f"{'psd':14} {'ratio':>5} {'N':>7} | one core: {'polydem':>9} {'LMP multi':>9} {'LMP bin':>9} {'ratio':>6} | "
      f"two cores: {'pd 1xT':>9} {'pd Rx1':>9} {'LMP multi':>9} {'LMP bin':>9} {'ratio':>6}")
def fmt(x):
    return f"{x:9.3g}" if x == x else f"{'-':>9}"
def best(*xs):
    xs = [x for x in xs if x == x]
    return max(xs) if xs else float("nan")
for psd, ratio in cases:
    sel = [r for r in rows if r["psd"] == psd and float(r["size_ratio"]) == ratio]
    def med(code, pred):
        v = [float(r["particle_steps_per_second"]) for r in sel if r["code"] == code and pred(r)]
        return statistics.median(v) if v else float("nan")
    one = lambda r: r["ranks"] == "1" and r["threads"] == "1"
    s1 = med("polydem", one)
    l1m = med("lammps", lambda r: one(r) and r["method"].startswith("multi"))
    l1b = med("lammps", lambda r: one(r) and r["method"] == "bin")
    pt = med("polydem", lambda r: r["ranks"] == "1" and r["threads"] != "1")
    pr = med("polydem", lambda r: r["ranks"] != "1")
    lm = med("lammps", lambda r: r["ranks"] != "1" and r["method"].startswith("multi"))
    lb = med("lammps", lambda r: r["ranks"] != "1" and r["method"] == "bin")
    r1 = s1 / best(l1m, l1b)
    r2 = best(pt, pr) / best(lm, lb)
    print(f"{psd:14} {ratio:5g} {sel[0]['n']:>7} | one core: {fmt(s1)} {fmt(l1m)} {fmt(l1b)} {r1:6.2f} | "
          f"two cores: {fmt(pt)} {fmt(pr)} {fmt(lm)} {fmt(lb)} {r2:6.2f}")
print("(ratio: best polydem / best LAMMPS, particle-steps per second)")
print("\ntime split, median seconds (neighbor / force / comm / other, rebuilds):")
for psd, ratio in cases:
    for code, method_pred, layout, label in (
            ("polydem", lambda m: True, ("1", "1"), "polydem 1x1"),
            ("lammps", lambda m: m.startswith("multi"), ("1", "1"), "LAMMPS multi 1"),
            ("lammps", lambda m: m == "bin", ("1", "1"), "LAMMPS bin 1"),
            ("polydem", lambda m: True, ("1", "T"), "polydem 1xT"),
            ("polydem", lambda m: True, ("R", "1"), "polydem Rx1"),
            ("lammps", lambda m: m.startswith("multi"), ("R", "1"), "LAMMPS multi R"),
            ("lammps", lambda m: m == "bin", ("R", "1"), "LAMMPS bin R")):
        def fits(r):
            rk = r["ranks"] == "1" if layout[0] == "1" else r["ranks"] != "1"
            th = r["threads"] == "1" if layout[1] == "1" else r["threads"] != "1"
            return rk and th
        sel = [r for r in split if r["code"] == code and r["psd"] == psd and float(r["size_ratio"]) == ratio
               and method_pred(r["method"]) and fits(r)]
        if not sel:
            continue
        m = {k: statistics.median(float(r[k] or 0) for r in sel) for k in ("seconds", "neighbor", "force", "comm", "other", "rebuilds")}
        print(f"  {psd:14} {ratio:5g} {label:15} total {m['seconds']:8.3f}: {m['neighbor']:7.3f} / {m['force']:7.3f} / "
              f"{m['comm']:7.3f} / {m['other']:7.3f}, {m['rebuilds']:.0f} rebuilds")
if shear_rows:
    print("\ntriaxial stage (constant p', the servo on) beside the plain run stage, particle-steps per second, medians;")
    print("servo: its commands' share of the stage's wall time (median); triaxial / run: the rates' ratio:")
    print(f"{'psd':14} {'ratio':>5} {'N':>7} | {'layout':6} {'run':>9} {'triaxial':>9} {'tri/run':>7} {'servo %':>7} "
          f"| force / comm / other s (triaxial)")
    layouts = (("1x1", lambda r: r["ranks"] == "1" and r["threads"] == "1"),
               ("1xT", lambda r: r["ranks"] == "1" and r["threads"] != "1"),
               ("Rx1", lambda r: r["ranks"] != "1"))
    for psd, ratio in sorted({(r["psd"], float(r["size_ratio"])) for r in shear_rows}, key=lambda c: (c[0] != "log", c[1])):
        for name, fits in layouts:
            def rates(rs):
                return [float(r["particle_steps_per_second"]) for r in rs
                        if r["code"] == "polydem" and r["psd"] == psd and float(r["size_ratio"]) == ratio and fits(r)]
            plain, shear = rates(rows), rates(shear_rows)
            if not shear:
                continue
            sp = [r for r in every_split if r["method"] == "triaxial" and r["psd"] == psd
                  and float(r["size_ratio"]) == ratio and fits(r)]
            servo = statistics.median(100 * float(r["servo"] or 0) / float(r["seconds"]) for r in sp)
            parts = {k: statistics.median(float(r[k] or 0) for r in sp) for k in ("force", "comm", "other")}
            p = statistics.median(plain) if plain else float("nan")
            t = statistics.median(shear)
            print(f"{psd:14} {ratio:5g} {sp[0]['n']:>7} | {name:6} {fmt(p)} {fmt(t)} {t / p:7.3f} {servo:7.2f} "
                  f"| {parts['force']:.3f} / {parts['comm']:.3f} / {parts['other']:.3f}")
PY
