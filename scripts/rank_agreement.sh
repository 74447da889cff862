#!/usr/bin/env bash
# How far the same deck agrees between rank counts over a long run (the README's claim): runs
# tests/decks/quick.toml (1500 particles, compressed to a dense packing, then relaxed at a higher
# friction; STEPS1 + STEPS2 steps, thermo every THERMO steps) on each of RANKS, then prints for
# each rank count against the first: the last row where every column is bitwise equal, and the
# largest relative difference of p, eta and z_mech row by row, at a few checkpoints in time.
# Usage: bash scripts/rank_agreement.sh [build/polydem]   (RANKS="1 2 4" STEPS1=20000 STEPS2=60000)
set -euo pipefail
exe=${1:-build/polydem}; exe=$(cd "$(dirname "$exe")" && pwd)/$(basename "$exe")
src=$(cd "$(dirname "$0")/.." && pwd)
ranks=${RANKS:-1 2 4}; steps1=${STEPS1:-20000}; steps2=${STEPS2:-60000}; thermo=${THERMO:-1000}
work=${WORK:-$(mktemp -d)}; mkdir -p "$work"; cd "$work"
for np in $ranks; do
  mpiexec -np "$np" --oversubscribe --allow-run-as-root "$exe" "$src/tests/decks/quick.toml" \
    --set sample.solid_fraction=0.3 --set sample.particles=1500 --set "stage.1.steps=$steps1" \
    --set 'stage.1.strain_rate=[-2e3,-2e3,-2e3]' --set "stage.2.steps=$steps2" --set "output.thermo=$thermo" \
    --set run.max_overlap=0.5 --set output.directory="\"np$np\"" --overwrite --threads 1 > "np$np.log"
done
/usr/bin/python3 - $ranks <<'PY'
import csv, sys
ranks = sys.argv[1:]
runs = {r: list(csv.DictReader(open(f"np{r}/thermo.csv"))) for r in ranks}
base = runs[ranks[0]]
for r in ranks[1:]:
    other = runs[r]
    assert [x["step"] for x in other] == [x["step"] for x in base]
    last_equal = None
    for a, b in zip(base, other):
        if a != b: break
        last_equal = a["step"]
    print(f"{ranks[0]} vs {r} ranks: rows bitwise equal up to step {last_equal} (of {base[-1]['step']})")
    for col in ("p", "eta", "z_mech"):
        worst = []
        for a, b in zip(base, other):
            va, vb = float(a[col]), float(b[col])
            worst.append((abs(va - vb) / max(abs(va), 1e-300), int(a["step"])))
        marks = [len(worst) // 4, len(worst) // 2, 3 * len(worst) // 4, len(worst) - 1]
        print(f"  {col}: relative difference " + ", ".join(f"step {worst[m][1]}: {worst[m][0]:.1e}" for m in marks)
              + f"; largest {max(worst)[0]:.1e} at step {max(worst)[1]}")
PY
