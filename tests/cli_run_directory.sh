#!/usr/bin/env bash
# A run directory belongs to one run (README, Running): a fresh run records its identity in
# run.toml and refuses a directory holding an earlier run's outputs unless --overwrite clears them
# (polydem's outputs only); a restart refuses a checkpoint of another run, a deck with fewer stages
# than the checkpoint's position, and deck changes it cannot honour (another sample, another time
# step), and lists the changes it applies or ignores. Every refusal leaves the directory as it was.
set -euo pipefail
exe=$1; src=$2
work=$(mktemp -d); [ -n "${KEEP:-}" ] || trap 'rm -rf "$work"' EXIT; echo "work: $work"
cd "$work"
quick="$src/tests/decks/quick.toml"
# Stage 1: steps 1-250, stage 2: 251-400; checkpoints at 100, 200 (stage 1), 300, 400 (stage 2).
base=(--set sample.particles=200 --set stage.1.steps=250 --set stage.2.steps=150 --set output.thermo=50
      --set output.checkpoint=100 --set output.keep_checkpoints=10 --threads 1)
fail() { echo "FAIL: $*"; exit 1; }
state() { (cd "$1" && find . -type f | sort | xargs md5sum); }
run_id() { sed -n 's/^run_id = "\(.*\)"$/\1/p' "$1/run.toml"; }
refused() {  # refused DIR PATTERN ARGS...: exit status $status (default 2), PATTERN in the message, DIR untouched
  local dir=$1 pattern=$2; shift 2
  local before msg rc
  before=$(state "$dir")
  set +e; msg=$("$exe" "$@" 2>&1); rc=$?; set -e
  [ $rc != 0 ] || fail "accepted (exit 0): $*"$'\n'"$msg"
  [ $rc = "${status:-2}" ] || fail "exit status $rc, not ${status:-2} (README, Exit status): $*"$'\n'"$msg"
  echo "$msg" | grep -q -- "$pattern" || fail "message lacks '$pattern': $msg"
  [ "$(state "$dir")" = "$before" ] || fail "$dir was touched by a refused run: $*"
  echo "refused as expected: $(echo "$msg" | grep -- "$pattern" | head -1)"
}

# --- A run's identity: run.toml with a run id; its checkpoints carry it -------------------------
"$exe" "$quick" "${base[@]}" --set output.directory='"a"' > a.log
id_a=$(run_id a)
[[ $id_a =~ ^[0-9a-f]{16}$ ]] || fail "no run id in a/run.toml"
grep -q '^deck_hash = "[0-9a-f]\{16\}"' a/run.toml && grep -q '^sample_hash = "[0-9a-f]\{16\}"' a/run.toml \
  || fail "run.toml lacks the deck or sample hash"

# --- Item 3: a fresh run into a used directory ----------------------------------------------------
refused a "--overwrite" "$quick" "${base[@]}" --set output.directory='"a"'
refused a "--overwrite" "$quick" "${base[@]}" --set output.directory='"a"' --check
# --overwrite removes polydem's outputs only; the new run has its own id. Killed before its first
# checkpoint (here: it writes none), a --restart of the directory finds no checkpoint instead of
# resuming the earlier run.
echo "keep me" > a/notes.txt; mkdir -p a/plots; echo png > a/plots/figure.png; echo mine > a/checkpoint_notes.txt
"$exe" "$quick" "${base[@]}" --set output.directory='"a"' --set output.checkpoint=0 --overwrite > b.log
grep -q -- "--overwrite: removed" b.log || fail "no line about the removed outputs"
[ "$(cat a/notes.txt)" = "keep me" ] && [ -f a/plots/figure.png ] && [ -f a/checkpoint_notes.txt ] \
  || fail "--overwrite removed files that are not polydem's"
[ ! -e a/latest ] && [ -z "$(ls a | grep '^checkpoint_.*\.h5$' || true)" ] || fail "--overwrite left the earlier checkpoints"
id_b=$(run_id a)
[[ $id_b =~ ^[0-9a-f]{16}$ ]] && [ "$id_b" != "$id_a" ] || fail "the new run kept the earlier run's id ($id_a, $id_b)"
status=3 refused a "no checkpoint" "$quick" "${base[@]}" --set output.directory='"a"' --restart a

# --- The restart identity check --------------------------------------------------------------------
"$exe" "$quick" "${base[@]}" --set output.directory='"c"' > c.log
id_c=$(run_id c)
# c's checkpoint into a (run b): refused, a untouched
refused a "belongs to run $id_c" "$quick" "${base[@]}" --set output.directory='"a"' --restart c/checkpoint_0000000300.h5
# into an empty directory: a branch of run c (the directory takes c's id)
"$exe" "$quick" "${base[@]}" --set output.directory='"branch"' --restart c/checkpoint_0000000300.h5 > branch.log
[ "$(run_id branch)" = "$id_c" ] || fail "a branch did not take its checkpoint's run id"
cmp -s <(tail -n +2 c/final.data) <(tail -n +2 branch/final.data) || fail "the branch differs from run c"
# --overwrite with --restart: a branch into a used directory, cleared first; refused when the
# checkpoint is one of the files it would clear.
refused c "would clear" "$quick" "${base[@]}" --set output.directory='"c"' --restart c/checkpoint_0000000300.h5 --overwrite
cp -r a a_copy
"$exe" "$quick" "${base[@]}" --set output.directory='"a_copy"' --restart c/checkpoint_0000000300.h5 --overwrite > ab.log
[ "$(run_id a_copy)" = "$id_c" ] && [ -f a_copy/notes.txt ] || fail "a branch with --overwrite: wrong id or foreign file lost"
cmp -s <(tail -n +2 c/final.data) <(tail -n +2 a_copy/final.data) || fail "the branch with --overwrite differs from run c"

# --- Item 2: a deck with fewer stages than the checkpoint's position -------------------------------
awk '/^\[\[stage\]\]/ {n++} n == 2 && /^\[output\]/ {n = 3} n != 2 {print}' "$quick" > one_stage.toml
grep -c '^\[\[stage\]\]' one_stage.toml | grep -qx 1 || fail "one_stage.toml: expected one stage"
one=(--set sample.particles=200 --set stage.1.steps=250 --set output.thermo=50 --set output.checkpoint=100
     --set output.keep_checkpoints=10 --threads 1)
refused c "stages" one_stage.toml "${one[@]}" --set output.directory='"c"' --restart c
refused c "stages" one_stage.toml "${one[@]}" --set output.directory='"c"' --restart c/checkpoint_0000000300.h5 --check
# A periodic checkpoint on a run stage's last step is that stage's end: with no stage after it
# there is nothing to run (as for a stage-end checkpoint), whatever the deck's stage count.
"$exe" "$quick" "${base[@]}" --set stage.1.steps=200 --set stage.2.steps=200 --set output.directory='"e"' > e.log
refused e "nothing to run" one_stage.toml "${one[@]}" --set stage.1.steps=200 --set output.directory='"e"' \
  --restart e/checkpoint_0000000200.h5
# The same checkpoint (the end of run e's last stage) with run e's own deck: the run is over, as
# after a crash between that checkpoint and the exit. Exit 0, nothing touched; with final.data
# lost too, the restart writes it again from the checkpoint, byte for byte.
before=$(state e)
"$exe" "$quick" "${base[@]}" --set stage.1.steps=200 --set stage.2.steps=200 --set output.directory='"e"' \
  --restart e/checkpoint_0000000400.h5 > e2.log || fail "the restart of a complete run failed: $(cat e2.log)"
grep -q "nothing left to run" e2.log && grep -q "is complete" e2.log || fail "no 'complete' message: $(cat e2.log)"
[ "$(state e)" = "$before" ] || fail "the restart of a complete run touched e/"
# --check says the same before the restart is tried, and touches nothing either.
"$exe" "$quick" "${base[@]}" --set stage.1.steps=200 --set stage.2.steps=200 --set output.directory='"e"' \
  --restart e --check > e2c.log || fail "--check of a complete run failed: $(cat e2c.log)"
grep -q "is complete: the restart would run no step and write nothing" e2c.log || fail "--check: $(cat e2c.log)"
[ "$(state e)" = "$before" ] || fail "--check of a complete run touched e/"
mv e/final.data e_final.data
"$exe" "$quick" "${base[@]}" --set stage.1.steps=200 --set stage.2.steps=200 --set output.directory='"e"' \
  --restart e --check > e3c.log || fail "--check of a complete run without final.data failed: $(cat e3c.log)"
grep -q "is complete: the restart would run no step, only final.data" e3c.log || fail "--check: $(cat e3c.log)"
"$exe" "$quick" "${base[@]}" --set stage.1.steps=200 --set stage.2.steps=200 --set output.directory='"e"' \
  --restart e > e3.log || fail "the restart of a complete run without final.data failed: $(cat e3.log)"
cmp -s e/final.data e_final.data || fail "final.data written again differs from the run's"

# --- Item 9: deck changes at a restart -------------------------------------------------------------
refused c "sample.particles" "$quick" "${base[@]}" --set sample.particles=300 --set output.directory='"c"' \
  --restart c/checkpoint_0000000300.h5
refused c "sample.seed" "$quick" "${base[@]}" --set sample.seed=8 --set output.directory='"c"' \
  --restart c/checkpoint_0000000300.h5
refused c "run.timestep" "$quick" "${base[@]}" --set run.timestep=3e-9 --set output.directory='"c"' \
  --restart c/checkpoint_0000000300.h5
# The type of the stage the checkpoint is in (stage 2 at step 300): its state is that of a run
# stage, so another type is refused (README, Restart: "refused: another type for the stage the
# checkpoint is in"). Stage 2 as an equilibrate stage, its other keys valid:
awk '/^\[\[stage\]\]/ {n++} n == 2 && /^type = / {print "type = \"equilibrate\""; next}
     n == 2 && /^steps = / {print "max_steps = 150"; print "pressure = 1e5"; next} {print}' "$quick" > other_type.toml
grep -q '^type = "equilibrate"' other_type.toml && grep -q '^pressure = 1e5' other_type.toml || fail "other_type.toml: $(cat other_type.toml)"
refused c "stage.2.type" other_type.toml --set sample.particles=200 --set stage.1.steps=250 --set output.thermo=50 \
  --set output.checkpoint=100 --set output.keep_checkpoints=10 --threads 1 --set output.directory='"c"' \
  --restart c/checkpoint_0000000300.h5
cp -r c c2
"$exe" "$quick" "${base[@]}" --set output.directory='"c2"' --restart c2/checkpoint_0000000300.h5 \
  --set neighbor.skin=0.3 --set neighbor.method=bin --set material.restitution=0.6 --set material.friction=0.5 \
  --set stage.2.steps=160 --set run.max_overlap=0.4 --set run.check_interval=7 --set 'run.gravity=[0.0,0.0,-1.0]' \
  --set material.density=2000 --set stage.1.steps=260 --set stage.2.friction=0.2 > changed.log
for pattern in "neighbor.skin: .*ignored" "neighbor.method: .*ignored" "material.restitution: .*applied" \
               "material.friction: .*ignored" "stage.2.steps: .*applied" "run.max_overlap: .*applied" \
               "run.check_interval: .*applied" "run.gravity: .*applied" \
               "material.density: .*applied (to the inertial numbers" "stage.1.steps: .*ignored (stage 1 ended" \
               "stage.2.friction: .*ignored (a stage's friction is set at its start"; do
  grep -q "$pattern" changed.log || { cat changed.log; fail "restart report lacks '$pattern'"; }
done
# "auto" keeps the checkpoint's time step, though the density that the automatic one follows changed.
dt=$(grep -o "timestep: auto, dt = .* = [0-9.e+-]* s" c.log | grep -o "[0-9.e+-]* s$")
[ -n "$dt" ] && grep -q "done: 110 steps, dt = $dt" changed.log || { cat changed.log; fail "the changed stage length or the checkpoint's dt ($dt) was not kept"; }
# The same deck: no difference listed.
"$exe" "$quick" "${base[@]}" --set output.directory='"c2"' --restart c2/checkpoint_0000000300.h5 > same.log
! grep -q "restart: the deck against" same.log || { cat same.log; fail "differences listed for the same deck"; }
cmp -s <(tail -n +2 c/final.data) <(tail -n +2 c2/final.data) || fail "the restart with the same deck differs"
echo "cli_run_directory: ok"
