#!/usr/bin/env bash
# The exit statuses of README's table (src/app/exit_status.hpp), each from a real run: 2 for the
# command line and the deck, 3 for a refused data file, sample or checkpoint, 4 for a safety stop,
# 5 for a stop by SIGTERM or SIGINT (checkpoint written), 6 for a triaxial stage's wall-time
# budget (checkpoint written); a second signal while stopping kills at once (128 + signal), as
# does a signal before the handlers are installed (during the sample generation).
# Also the last stage's end-of-stage checkpoint message.
set -euo pipefail
exe=$1; src=$2
work=$(mktemp -d); [ -n "${KEEP:-}" ] || trap 'rm -rf "$work"' EXIT
cd "$work"
quick="$src/tests/decks/quick.toml"
small=(--set sample.particles=200 --threads 1)
expect() {  # expect STATUS WHAT COMMAND...: runs it, output in last.log
  local want=$1 what=$2; shift 2
  set +e; "$@" > last.log 2>&1; local rc=$?; set -e
  [ "$rc" = "$want" ] || { echo "$what: expected exit $want, got $rc"; cat last.log; exit 1; }
}

# The command line: CLI11's own codes (105, 106, 109) become 2; --help and --version stay 0.
expect 2 "no input deck" "$exe"
expect 2 "--threads out of range" "$exe" "$quick" --threads 0
expect 2 "unknown option" "$exe" "$quick" --no-such-option
expect 2 "missing deck file" "$exe" no_such_deck.toml
expect 0 "--help" "$exe" --help
expect 0 "--version" "$exe" --version
# The deck.
expect 2 "value out of range" "$exe" "$quick" --set material.poisson_ratio=0.7
expect 2 "a --set that does not parse" "$exe" "$quick" --set 'sample.particles=[1,'

# Data files: a good run's initial.data read back, then a missing and a malformed one.
"$exe" "$quick" "${small[@]}" --set stage.1.steps=10 --set stage.2.steps=0 --set output.directory='"o"' > o.log
cat > from_file.toml <<TOML
[material]
shear_modulus = 29e9
density = 2650.0
[sample]
file = "DATA"
[[stage]]
type = "run"
steps = 10
[output]
directory = "f"
TOML
sed 's#DATA#o/initial.data#' from_file.toml > good.toml
expect 0 "a run from a data file" "$exe" good.toml --threads 1
sed 's#DATA#missing.data#' from_file.toml > missing.toml
expect 3 "missing data file" "$exe" missing.toml --threads 1 --overwrite
grep -q "missing.data" last.log || { echo "no file named"; cat last.log; exit 1; }
head -c 300 o/initial.data > cut.data
sed 's#DATA#cut.data#' from_file.toml > cut.toml
expect 3 "truncated data file" "$exe" cut.toml --threads 1 --overwrite
# A cloud that cannot be made (one sphere: the box would be under twice its diameter).
expect 3 "a sample that cannot be made" "$exe" "$quick" --set sample.particles=1 --set output.directory='"n"' --threads 1
grep -q "sample: box side" last.log || { echo "no sample message"; cat last.log; exit 1; }
[ ! -e n ] || { echo "output written for a sample that could not be made"; exit 1; }
# A checkpoint that is no checkpoint.
head -c 3000 o/initial.data > broken.h5
expect 3 "a corrupt checkpoint" "$exe" "$quick" "${small[@]}" --set output.directory='"b"' --restart broken.h5
grep -q "broken.h5" last.log || { echo "checkpoint not named"; cat last.log; exit 1; }

# Safety stop: a time step far above the automatic one under fast compression.
expect 4 "safety stop" "$exe" "$quick" --set sample.particles=300 --set stage.1.steps=4000 \
  --set 'stage.1.strain_rate=[-3e4,-3e4,-3e4]' --set run.timestep=2e-8 --set run.check_interval=10 \
  --set output.directory='"s"' --threads 1
grep -q "polydem state at safety stop" s/final.data || { echo "no state file at the stop"; exit 1; }

# Signals: the run is long; once its thermo.csv exists the handlers are in place.
long=("$exe" "$quick" "${small[@]}" --set stage.1.steps=100000000 --set output.thermo=1000)
for sig in TERM INT; do
  rm -rf "g$sig"
  "${long[@]}" --set output.directory="\"g$sig\"" > "g$sig.log" 2>&1 &
  pid=$!
  for _ in $(seq 1 600); do [ -s "g$sig/thermo.csv" ] && break; sleep 0.05; done
  [ -s "g$sig/thermo.csv" ] || { echo "the run did not start"; cat "g$sig.log"; exit 1; }
  kill -"$sig" $pid
  set +e; wait $pid; rc=$?; set -e
  [ $rc = 5 ] || { echo "SIG$sig: expected exit 5, got $rc"; cat "g$sig.log"; exit 1; }
  grep -q "stopped by SIG$sig: checkpoint" "g$sig.log" || { echo "no stop message"; cat "g$sig.log"; exit 1; }
  [ -s "g$sig/latest" ] || { echo "no checkpoint after SIG$sig"; exit 1; }
done
# A second signal while the first stop is under way: its default action, no checkpoint. (Two
# signals of one kind sent at once may reach the process as one, as POSIX allows: SIGINT and
# SIGTERM, handled in either order, so death by either.)
rm -rf g2
"${long[@]}" --set output.directory='"g2"' > g2.log 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -s g2/thermo.csv ] && break; sleep 0.05; done
kill -INT $pid; kill -TERM $pid
set +e; wait $pid; rc=$?; set -e
[ $rc = 130 ] || [ $rc = 143 ] || { echo "SIGINT and SIGTERM: expected death by a signal (130, 143), got $rc"; cat g2.log; exit 1; }
[ ! -e g2/latest ] || { echo "a checkpoint after the second signal"; exit 1; }

# A signal before the handlers are installed (README: they are, once the sample is made): the
# process ends by it at once (143), with no checkpoint. A "spheres placed" line means the cloud is
# still being generated (written after 2 s of it; 1e6 spheres take several times that on any
# machine here, and the run is killed at the first line).
rm -rf early
"$exe" "$quick" --set sample.particles=1000000 --set output.directory='"early"' --threads 1 > early.log 2>&1 &
pid=$!
for _ in $(seq 1 1200); do grep -q "spheres placed" early.log && break; sleep 0.05; done
grep -q "spheres placed" early.log || { echo "no generation progress line"; cat early.log; kill $pid; exit 1; }
kill -TERM $pid
set +e; wait $pid; rc=$?; set -e
[ $rc = 143 ] || { echo "SIGTERM during the sample generation: expected death by it (143), got $rc"; cat early.log; exit 1; }
[ ! -e early/latest ] && ! grep -q "stopped by" early.log || { echo "a stop or checkpoint before the handlers"; exit 1; }

# The wall-time budget of a triaxial stage: its own status, a checkpoint to go on from.
expect 6 "wall-time budget" "$exe" "$src/inputs/demo.toml" --set sample.particles=250 --set sample.size_ratio=2.0 \
  --set sample.solid_fraction=0.3 --set stage.1.max_inertial_number=0.2 --set stage.2.max_steps=3000 \
  --set stage.3.wall_time=1e-6 --set output.thermo=1000 --set output.snapshot=0 --set output.directory='"w"' --threads 1
grep -q "wall-time budget used: checkpoint" last.log || { echo "no wall-time message"; cat last.log; exit 1; }
expect 6 "wall-time budget, restarted" "$exe" "$src/inputs/demo.toml" --set sample.particles=250 --set sample.size_ratio=2.0 \
  --set sample.solid_fraction=0.3 --set stage.1.max_inertial_number=0.2 --set stage.2.max_steps=3000 \
  --set stage.3.wall_time=1e-6 --set output.thermo=1000 --set output.snapshot=0 --set output.directory='"w"' --threads 1 --restart w

# The last stage's checkpoint names no stage after it.
"$exe" "$quick" "${small[@]}" --set stage.1.steps=20 --set stage.2.steps=20 --set output.stage_checkpoints=true \
  --set output.directory='"l"' > l.log
grep -q "end of stage 1: checkpoint .* to run stage 2 on" l.log || { echo "stage 1's message"; cat l.log; exit 1; }
grep -q "end of stage 2: checkpoint .* (the last stage: " l.log || { echo "last stage's message"; cat l.log; exit 1; }
! grep -q "stage 3" l.log || { echo "a stage 3 that does not exist"; cat l.log; exit 1; }
echo "cli_exit_status: ok"
