#!/usr/bin/env bash
# scripts/plot.py on a tiny run's outputs (SOURCE_DIR is the checkout): it must print PNG paths, each a non-empty file, and
# skip the inputs the run does not have with a message. Usage: check_plot.sh POLYDEM SOURCE_DIR
# WORK_DIR PYTHON. Exit 77 (CTest: skipped) when matplotlib is missing.
set -euo pipefail
polydem=$1 source_dir=$2 work=$3 python=$4
"$python" -c "import matplotlib, numpy" 2>/dev/null || { echo "check_plot.sh: python3-matplotlib missing"; exit 77; }
rm -rf "$work"
mkdir -p "$work"
# A deck of its own (plain "run" stages: a squeeze, then a relaxation), so that the test does not
# follow the demo's stage protocol as it changes.
cat >"$work/tiny.toml" <<DECK
[material]
shear_modulus = 29e9
poisson_ratio = 0.2
density = 2650.0
friction = 0.15
[sample]
psd = "log-linear"
size_ratio = 3.0
d_max = 1.0e-3
particles = 200
seed = 7
solid_fraction = 0.3
[[stage]]
type = "run"
steps = 200
strain_rate = [-1000.0, -1000.0, -1000.0]
[[stage]]
type = "run"
steps = 50
[output]
directory = "$work/run"
thermo = 10
DECK
"$polydem" "$work/tiny.toml" >"$work/polydem.log" 2>&1 || { cat "$work/polydem.log"; exit 1; }
# Distributions at two strains, in the layout analysis/distributions.hpp documents (a plain run writes
# none: they come from triaxial stages).
{ echo "stage,step,axial_strain,contacts,mean_normal_force,bin_lo,bin_hi,count,pdf"
  for s in 100:0 900:0.01; do for k in 0 1 2 3; do
    echo "3,${s%%:*},${s##*:},10,0.5,0.$k,0.$((k + 1)),$((4 - k)),$((4 - k))"; done; done; } > "$work/run/force_distribution.csv"
{ echo "stage,step,axial_strain,contacts_per_particle,particles,fraction"
  for s in 100:0 900:0.01; do for c in 0 1 2 3 4; do echo "3,${s%%:*},${s##*:},$c,2,0.2"; done; done; } > "$work/run/connectivity.csv"
"$python" "$source_dir/scripts/plot.py" "$work/run" | tee "$work/plot.log"
for f in fig12_force_pdf_by_strain fig13_connectivity_by_strain; do
  grep -q "$f.png" "$work/plot.log" || { echo "check_plot.sh: $f.png not written"; exit 1; }
done
pngs=$(grep '\.png$' "$work/plot.log" || true)
[ -n "$pngs" ] || { echo "check_plot.sh: no PNG printed"; exit 1; }
for png in $pngs; do
  [ -s "$png" ] || { echo "check_plot.sh: $png is missing or empty"; exit 1; }
  head -c 8 "$png" | od -An -c | grep -q 'P   N   G' || { echo "check_plot.sh: $png is not a PNG"; exit 1; }
done
echo "check_plot.sh: $(echo "$pngs" | wc -w) PNGs OK"
