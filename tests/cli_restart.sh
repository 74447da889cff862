#!/usr/bin/env bash
# End to end: a run stopped by SIGTERM writes a checkpoint and exits with status 5; --restart continues
# it to the same final state, bit for bit, as a run that was never interrupted, with the same time
# series (thermo.csv, series.h5) and distributions, and no rows of the interrupted run after its
# checkpoint. Also a corrupt
# checkpoint is refused with a clear message before anything is written. A checkpoint written at the
# end of a stage starts the next stage afresh (the branch point of a series of shear runs).
set -euo pipefail
exe=$1; src=$2
work=$(mktemp -d); [ -n "${KEEP:-}" ] || trap 'rm -rf "$work"' EXIT; echo "work: $work"
cd "$work"
common=(--set sample.particles=250 --set sample.size_ratio=2.0 --set sample.solid_fraction=0.3
        --set stage.1.max_inertial_number=0.2 --set stage.2.max_steps=3000 --set output.thermo=1000
        --set output.checkpoint=2000 --set 'output.distribution_strains=[0.0,0.005]' --threads 1)

"$exe" "$src/inputs/demo.toml" "${common[@]}" --set output.directory='"whole"' > whole.log

"$exe" "$src/inputs/demo.toml" "${common[@]}" --set output.directory='"cut"' > cut.log 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -f cut/latest ] && break; sleep 0.05; done
[ -f cut/latest ] || { echo "no checkpoint appeared"; cat cut.log; exit 1; }
kill -TERM $pid
set +e; wait $pid; rc=$?; set -e
[ $rc = 5 ] || { echo "SIGTERM: expected exit 5 (stopped by a signal, checkpoint written), got $rc"; cat cut.log; exit 1; }
grep -q "stopped by SIGTERM" cut.log || { echo "no stop message"; cat cut.log; exit 1; }

"$exe" "$src/inputs/demo.toml" "${common[@]}" --set output.directory='"cut"' --restart cut > resumed.log
# Same final state: every line after the title.
if ! cmp -s <(tail -n +2 whole/final.data) <(tail -n +2 cut/final.data); then
  echo "restarted run differs from the uninterrupted one"; diff <(tail -n +2 whole/final.data) <(tail -n +2 cut/final.data) | head; exit 1
fi

for f in thermo.csv force_distribution.csv connectivity.csv; do
  cmp -s "whole/$f" "cut/$f" || { echo "$f of the restarted run differs"; diff "whole/$f" "cut/$f" | head; exit 1; }
done

# A truncated checkpoint: refused, naming the file.
f=$(cat cut/latest); head -c 2000 "cut/$(basename "$f")" > broken.h5 2>/dev/null || head -c 2000 "$f" > broken.h5
set +e; msg=$("$exe" "$src/inputs/demo.toml" "${common[@]}" --set output.directory='"x"' --restart broken.h5 2>&1); rc=$?; set -e
[ $rc != 0 ] && echo "$msg" | grep -q "broken.h5" || { echo "corrupt checkpoint not refused clearly: $msg"; exit 1; }
[ ! -e x ] || { echo "output written despite a bad checkpoint"; exit 1; }
# A series branches from a prepared sample: a checkpoint written at the end of stage 2 restarts
# stage 3 afresh and, with the same settings, gives the uninterrupted run's final state exactly.
"$exe" "$src/inputs/demo.toml" "${common[@]}" --set output.directory='"staged"' --set output.stage_checkpoints=true \
  --set output.keep_checkpoints=100 > staged.log
prepared=$(grep -o "end of stage 2: checkpoint [^ ]*" staged.log | awk '{print $NF}')
[ -n "$prepared" ] && [ -f "$prepared" ] || { echo "no end-of-stage-2 checkpoint"; cat staged.log; exit 1; }
"$exe" "$src/inputs/demo.toml" "${common[@]}" --set output.directory='"branch"' --restart "$prepared" > branch.log
grep -q "stage 3/3" branch.log && ! grep -q "stage 2/3" branch.log || { echo "the branch did not start at stage 3"; cat branch.log; exit 1; }
cmp -s <(tail -n +2 staged/final.data) <(tail -n +2 branch/final.data) || { echo "branch differs from the uninterrupted run"; exit 1; }
cmp -s <(tail -n +2 staged/final.data) <(tail -n +2 whole/final.data) || { echo "stage checkpoints changed the run"; exit 1; }

# Outputs of a restart over a finished run's directory: thermo.csv and the distributions keep the
# rows up to the checkpoint, then the continued run writes the same rows again (no duplicates).
# The checkpoint: the first one after the first distribution (strain 0, the start of the shear),
# so that the second distribution (strain 0.005) is dropped and written again.
first=$(awk -F, 'NR == 2 {print $2}' staged/force_distribution.csv)
[ -n "$first" ] || { echo "no distribution written"; exit 1; }
cp -r staged again
ck=""
for f in again/checkpoint_*.h5; do
  n=$(basename "$f" .h5); n=$((10#${n#checkpoint_}))
  if [ "$n" -gt "$first" ]; then ck=$f; break; fi
done
[ -n "$ck" ] || { echo "no checkpoint in the shear stage"; exit 1; }
awk -F, 'NR > 1 {print $2}' staged/force_distribution.csv | sort -u | wc -l | grep -qx 2 \
  || { echo "expected distributions at two strains"; cat staged/force_distribution.csv; exit 1; }
"$exe" "$src/inputs/demo.toml" "${common[@]}" --set output.directory='"again"' --restart "$ck" > again.log
for f in thermo.csv force_distribution.csv connectivity.csv; do
  cmp -s "staged/$f" "again/$f" || { echo "$f after the restart differs"; diff "staged/$f" "again/$f" | head; exit 1; }
done
cmp -s <(tail -n +2 staged/final.data) <(tail -n +2 again/final.data) || { echo "restart over a finished run differs"; exit 1; }
# series.h5 holds thermo.csv's columns and rows (12 significant digits in the CSV).
py=/usr/bin/python3; [ -x "$py" ] || py=python3
"$py" - again/series.h5 again/thermo.csv <<'PY'
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")["series"]
names = open(sys.argv[2]).readline().strip().split(",")
csv = np.loadtxt(sys.argv[2], delimiter=",", skiprows=1)
columns = f.attrs["columns"]
columns = columns.decode() if isinstance(columns, bytes) else columns
assert columns == ",".join(names), (columns, names)
assert f.attrs["rows"] == csv.shape[0], (f.attrs["rows"], csv.shape)
for k, n in enumerate(names):
    assert np.allclose(f[n][:], csv[:, k], rtol=1e-11, atol=0), n
steps = csv[:, 0]
assert np.all(np.diff(steps) >= 0), "steps out of order"
PY
echo "cli_restart: ok"
