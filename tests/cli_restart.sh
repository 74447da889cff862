#!/usr/bin/env bash
# End to end: a run stopped by SIGTERM writes a checkpoint and exits cleanly; --restart continues
# it to the same final state, bit for bit, as a run that was never interrupted. Also a corrupt
# checkpoint is refused with a clear message before anything is written. A checkpoint written at the
# end of a stage starts the next stage afresh (the branch point of a series of shear runs).
set -euo pipefail
exe=$1; src=$2
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cd "$work"
common=(--set sample.particles=250 --set sample.size_ratio=2.0 --set sample.solid_fraction=0.3
        --set stage.1.max_inertial_number=0.2 --set stage.2.max_steps=3000 --set output.thermo=1000
        --set output.checkpoint=2000 --threads 1)

"$exe" "$src/inputs/demo.toml" "${common[@]}" --set output.directory='"whole"' > whole.log

"$exe" "$src/inputs/demo.toml" "${common[@]}" --set output.directory='"cut"' > cut.log 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -f cut/latest ] && break; sleep 0.05; done
[ -f cut/latest ] || { echo "no checkpoint appeared"; cat cut.log; exit 1; }
kill -TERM $pid
set +e; wait $pid; rc=$?; set -e
[ $rc = 0 ] || { echo "SIGTERM: expected a clean exit, got $rc"; cat cut.log; exit 1; }
grep -q "stopped by SIGTERM" cut.log || { echo "no stop message"; cat cut.log; exit 1; }

"$exe" "$src/inputs/demo.toml" "${common[@]}" --set output.directory='"cut"' --restart cut > resumed.log
# Same final state: every line after the title.
if ! cmp -s <(tail -n +2 whole/final.data) <(tail -n +2 cut/final.data); then
  echo "restarted run differs from the uninterrupted one"; diff <(tail -n +2 whole/final.data) <(tail -n +2 cut/final.data) | head; exit 1
fi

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
echo "cli_restart: ok"
