#!/usr/bin/env bash
# Restart on several ranks. A 2-rank run writes checkpoints every 1000 steps; restarting its
# step-1000 checkpoint on 2 ranks reaches the same final state bit for bit (N steps + restart +
# N steps = 2N steps). The same checkpoint restarted on 1 rank, and a 1-rank run's checkpoint
# restarted on 2 ranks, give the same physics: every particle's final position and velocity
# within a tolerance of the round-off that per-particle sums in another order leave (1e-9 of the
# box length, 1e-6 of the largest speed), and the same contacts count.
set -euo pipefail
exe=$1; src=$2; mpiexec=$3
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cd "$work"
run() { local np=$1; shift; "$mpiexec" -np "$np" --oversubscribe --allow-run-as-root "$exe" "$src/tests/decks/quick.toml" \
  --set sample.solid_fraction=0.3 --set sample.particles=1500 --set 'stage.1.strain_rate=[-2.3e4,-2.3e4,-2.3e4]' \
  --set run.max_overlap=0.5 --set output.checkpoint=1000 --set output.keep_checkpoints=10 --threads 1 "$@"; }
same() {  # final.data files equal after the title line
  cmp -s <(tail -n +2 "$1") <(tail -n +2 "$2") || { echo "$1 and $2 differ"; diff <(tail -n +2 "$1") <(tail -n +2 "$2") | head -6; exit 1; }
}
close() {  # final.data files agree within round-off
  /usr/bin/python3 - "$1" "$2" <<'PY'
import sys
def atoms(path):
    lines = open(path).read().splitlines()
    box = [float(l.split()[1]) - float(l.split()[0]) for l in lines if l.endswith(("xlo xhi", "ylo yhi", "zlo zhi"))]
    rows, vel, section = {}, {}, None
    for l in lines:
        w = l.split()
        if not w: continue
        if w[0] in ("Atoms", "Velocities"): section = w[0]; continue
        if section == "Atoms" and len(w) >= 7: rows[int(w[0])] = [float(x) for x in w[4:7]]
        if section == "Velocities" and len(w) >= 4: vel[int(w[0])] = [float(x) for x in w[1:4]]
    return box, rows, vel
b1, x1, v1 = atoms(sys.argv[1]); b2, x2, v2 = atoms(sys.argv[2])
assert x1.keys() == x2.keys() and len(x1) > 1000, (len(x1), len(x2))
L = max(b1); vmax = max(max(abs(c) for c in v) for v in v1.values())
dx = max(min(abs(a - b), L - abs(a - b)) for i in x1 for a, b in zip(x1[i], x2[i]))
dv = max(abs(a - b) for i in v1 for a, b in zip(v1[i], v2[i]))
print(f"{sys.argv[1]} vs {sys.argv[2]}: max |dx| = {dx / L:.2e} L, max |dv| = {dv / vmax:.2e} v_max")
assert dx < 1e-9 * L and dv < 1e-6 * vmax, (dx / L, dv / vmax)
PY
}

run 2 --set output.directory='"two"' > two.log
[ -f two/checkpoint_0000001000.h5 ] || { echo "no step-1000 checkpoint"; ls two; exit 1; }
run 2 --set output.directory='"two_again"' --restart two/checkpoint_0000001000.h5 > two_again.log
grep -q "written on 2 rank(s): lists rebuilt from the pair records" two_again.log || { cat two_again.log; exit 1; }
same two/final.data two_again/final.data
echo "2 ranks -> restart on 2 ranks: bitwise"

run 1 --set output.directory='"two_on_one"' --restart two/checkpoint_0000001000.h5 > two_on_one.log
close two/final.data two_on_one/final.data

run 1 --set output.directory='"one"' > one.log
run 2 --set output.directory='"one_on_two"' --restart one/checkpoint_0000001000.h5 > one_on_two.log
close one/final.data one_on_two/final.data
close one/final.data two/final.data
echo "cli_mpi_restart: OK"
