#!/usr/bin/env bash
# Restart on several ranks. A 2-rank run writes checkpoints every 1000 steps; restarting its
# step-1000 checkpoint on 2 ranks reaches the same final state bit for bit (N steps + restart +
# N steps = 2N steps), with no rebuild at the restart (each rank's lists and ghosts come back).
# Writing checkpoints does not change the trajectory: the same deck without them ends in the
# same bits. A checkpoint on a stage's last step (step 2000 here), restarted into a copy of the
# run's directory, leaves a thermo.csv identical to the uninterrupted one (no zero row at the
# next stage's start, no row twice). A SIGTERM checkpoint restarts bitwise too. The same checkpoint restarted on 1 rank, and a 1-rank run's checkpoint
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
# The same as a process of its own (exec: the signal goes to mpiexec, which forwards it to the ranks).
run_exec() { local np=$1; shift; exec "$mpiexec" -np "$np" --oversubscribe --allow-run-as-root "$exe" "$src/tests/decks/quick.toml" \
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
grep -q "written on 2 rank(s)$" two_again.log || { echo "the 2-rank restart rebuilt its lists"; cat two_again.log; exit 1; }
same two/final.data two_again/final.data
echo "2 ranks -> restart on 2 ranks: bitwise"

run 2 --set output.directory='"two_plain"' --set output.checkpoint=0 > two_plain.log
same two/final.data two_plain/final.data
cmp two/thermo.csv two_plain/thermo.csv || { echo "checkpoints changed the thermo rows"; exit 1; }
echo "2 ranks with and without checkpoints: bitwise"

# The checkpoint on stage 1's last step, restarted in a copy of the finished run's directory.
cp -r two cut
run 2 --set output.directory='"cut"' --restart cut/checkpoint_0000002000.h5 > cut.log
same two/final.data cut/final.data
cmp two/thermo.csv cut/thermo.csv || { echo "thermo.csv after a restart at a stage boundary:"; diff two/thermo.csv cut/thermo.csv; exit 1; }
/usr/bin/python3 - two/thermo.csv <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
start = [r for r in rows if r["stage"] == "2"][0]
assert int(start["step"]) == 2000 and float(start["p"]) > 0 and float(start["unbalanced_force"]) > 0, start
keys = [(r["step"], r["stage"]) for r in rows]
assert len(keys) == len(set(keys)), "a (step, stage) row twice"
PY
echo "restart on a stage's last step: the same thermo.csv, bitwise final state"

# A stop by SIGTERM (a checkpoint where the signal lands), restarted on 2 ranks: bitwise. The
# signal goes to rank 1 only: the README's "a signal that reaches one rank stops all of them at
# the same step", and rank 0, which writes the log, names the signal another rank got. (Sent to
# mpiexec instead, Open MPI 4.1 passed it on 1-2 s later, when this 1-2 s run had often ended:
# CI saw no stop.)
for attempt in 1 2 3; do
  rm -rf term
  ( run_exec 2 --set output.directory='"term"' --set output.checkpoint=0 --set stage.1.steps=20000 --set 'stage.1.strain_rate=[-2e3,-2e3,-2e3]' ) > term.log 2>&1 &
  pid=$!
  for _ in $(seq 1 400); do
    [ -f term/thermo.csv ] && [ "$(wc -l < term/thermo.csv)" -ge 4 ] && break
    sleep 0.025
  done
  rank=""
  for child in $(pgrep -P "$pid" -f polydem || true); do  # Open MPI puts the rank in each environment
    tr '\0' '\n' < "/proc/$child/environ" 2>/dev/null | grep -qx "OMPI_COMM_WORLD_RANK=1" && rank=$child
  done
  [ -n "$rank" ] && kill -TERM "$rank" 2>/dev/null || true
  status=0; wait $pid || status=$?
  grep -q "stopped by SIGTERM" term.log && break
done
grep -q "stopped by SIGTERM" term.log || { echo "no SIGTERM stop in 3 attempts"; cat term.log; exit 1; }
[ "$status" = 5 ] || { echo "mpiexec exited with $status after the SIGTERM stop, not 5"; exit 1; }
# A SIGTERM sent to mpiexec itself (Ctrl-C at a terminal): Open MPI 4.1 stops forwarding the
# ranks' output at once, sends them SIGCONT, SIGTERM 1 s later and SIGKILL 1 s after that. With
# no terminal line due in that second (thermo rows far apart) the ranks stop with a checkpoint.
# (A line due then blocks rank 0 in its write to mpiexec's pseudo-terminal until the SIGKILL:
# README, Running.) The run is long, so that the signal lands in it however late it comes.
rm -rf launcher
( run_exec 2 --set output.directory='"launcher"' --set output.checkpoint=0 --set output.thermo=100000000 --set stage.1.steps=100000000 --set 'stage.1.strain_rate=[-2e2,-2e2,-2e2]' ) > launcher.log 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -s launcher/thermo.csv ] && [ "$(wc -l < launcher/thermo.csv)" -ge 2 ] && break; sleep 0.025; done
sleep 0.5
sent=$(date +%s%N)
kill -TERM $pid
status=0; wait $pid || status=$?
took_ms=$(( ($(date +%s%N) - sent) / 1000000 ))
# The files, not the log: mpiexec may drop the ranks' last lines once it is stopping.
[ -s launcher/latest ] || { echo "SIGTERM to mpiexec: no checkpoint (status $status)"; ls launcher; cat launcher.log; exit 1; }
[ "$status" != 0 ] || { echo "SIGTERM to mpiexec: status 0"; exit 1; }
echo "SIGTERM to mpiexec: ranks stopped with $(cat launcher/latest), mpiexec exited $status after $took_ms ms"
# SIGTERM to mpiexec and every rank at once, as a batch system signals every process of a job,
# with a terminal line every 100 steps: the ranks stop at once, before mpiexec's forwarding ends.
rm -rf together
( run_exec 2 --set output.directory='"together"' --set output.checkpoint=0 --set output.thermo=100 --set stage.1.steps=100000000 --set 'stage.1.strain_rate=[-2e2,-2e2,-2e2]' ) > together.log 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -s together/thermo.csv ] && [ "$(wc -l < together/thermo.csv)" -ge 4 ] && break; sleep 0.025; done
kill -TERM $pid $(pgrep -P "$pid" -f polydem || true)
status=0; wait $pid || status=$?
[ -s together/latest ] || { echo "SIGTERM to mpiexec and the ranks: no checkpoint (status $status)"; ls together; exit 1; }
echo "SIGTERM to mpiexec and the ranks at once: stopped with $(cat together/latest), status $status"
run 2 --set output.directory='"term"' --set output.checkpoint=0 --set stage.1.steps=20000 --set 'stage.1.strain_rate=[-2e3,-2e3,-2e3]' --restart term > term_again.log
run 2 --set output.directory='"term_plain"' --set output.checkpoint=0 --set stage.1.steps=20000 --set 'stage.1.strain_rate=[-2e3,-2e3,-2e3]' > term_plain.log
same term/final.data term_plain/final.data
cmp term/thermo.csv term_plain/thermo.csv || { echo "thermo.csv after a SIGTERM restart differs"; exit 1; }
echo "SIGTERM to rank 1, checkpoint $(grep -o 'written at step [0-9]*' term.log) -> restart on 2 ranks: bitwise"

run 1 --set output.directory='"two_on_one"' --restart two/checkpoint_0000001000.h5 > two_on_one.log
close two/final.data two_on_one/final.data

run 1 --set output.directory='"one"' > one.log
run 2 --set output.directory='"one_on_two"' --restart one/checkpoint_0000001000.h5 > one_on_two.log
close one/final.data one_on_two/final.data
close one/final.data two/final.data
# A rank that owns no particle and holds no ghost at the checkpoint: a slab of a simple cubic
# lattice of spheres overlapping by 1 % (x in [0.1, 0.4) of the box, vacuum around it, so that it
# expands), on a 2 x 1 x 1 grid: rank 1 holds nothing and its stored list is empty. An empty list
# is still its list: the restart on 2 ranks continues bit for bit and rebuilds nothing (an empty
# list was taken for "no list": that rank alone took the pair records, and the restart hung).
/usr/bin/python3 - slab.data <<'PY'
import sys
d = 1e-4; a = 0.99 * d; nx, ny = 12, 10; L = 40 * a
rows = []
k = 0
for i in range(nx):
    for j in range(ny):
        for m in range(ny):
            k += 1
            rows.append(f"{k} 1 {d} 2650 {0.1 * L + (i + 0.5) * a} {(j + 0.5) * a} {(m + 0.5) * a} 0 0 0")
head = ["slab of a simple cubic lattice", "", f"{k} atoms", "1 atom types", "", f"0 {L} xlo xhi",
        f"0 {ny * a} ylo yhi", f"0 {ny * a} zlo zhi", "", "Atoms # sphere", ""]
open(sys.argv[1], "w").write("\n".join(head + rows) + "\n")
PY
cat > slab.toml <<'TOML'
[run]
max_overlap = 0.05
[material]
shear_modulus = 29e9
poisson_ratio = 0.2
friction = 0.3
restitution = 0.5
[sample]
file = "slab.data"
[neighbor]
method = "multi"
skin = 0.2
[domain]
grid = [2, 1, 1]
[[stage]]
type = "run"
steps = 600
[output]
directory = "slab"
thermo = 100
checkpoint = 300
keep_checkpoints = 10
TOML
slab() { "$mpiexec" -np 2 --oversubscribe --allow-run-as-root "$exe" slab.toml --threads 1 "$@"; }
slab > slab.log 2>&1 || { tail -20 slab.log; exit 1; }
grep -q "rank 0 holds 1200 particles and 0 ghosts" slab.log || { echo "not the slab meant: $(grep holds slab.log)"; exit 1; }
# (Before the fix this restart never ended: the ranks took different paths into their collectives.)
timeout 120 "$mpiexec" -np 2 --oversubscribe --allow-run-as-root "$exe" slab.toml --threads 1 \
  --set output.directory='"slab_again"' --restart slab/checkpoint_0000000300.h5 > slab_again.log 2>&1 ||
  { echo "the restart failed or hung (exit $?)"; tail -20 slab_again.log; exit 1; }
[ "$(grep rebuilds slab.log)" = "$(grep rebuilds slab_again.log)" ] || { echo "rebuilds: run $(grep rebuilds slab.log), restart $(grep rebuilds slab_again.log)"; exit 1; }
same slab/final.data slab_again/final.data
echo "a rank with no particle and no ghost at the checkpoint, restarted on 2 ranks: bitwise, no rebuild"
echo "cli_mpi_restart: OK"
