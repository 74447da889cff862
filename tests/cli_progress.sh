#!/usr/bin/env bash
# The progress line goes to a terminal only, and its ETA comes from the stage's real end: a run
# stage's steps, a triaxial stage's axial strain, "unknown" for a servo's equilibrium (not a count
# to max_steps). A log (stdout to a file) gets the thermo lines and no escape codes. The terminal
# part runs under script(1), a pseudo-terminal; it is skipped where script is missing.
set -euo pipefail
exe=$1; src=$2
work=$(mktemp -d); [ -n "${KEEP:-}" ] || trap 'rm -rf "$work"' EXIT
cd "$work"
# The progress line comes at most once a second, so each stage must run for seconds on a fast
# idle machine too: 1000 particles (stage 1 about 3.7 s, the shear about 7.6 s on the dev VM,
# 2026-12-18). With 250 particles both took under a second there and the test failed unloaded.
demo=("$exe" "$src/inputs/demo.toml" --set sample.particles=1000 --set sample.size_ratio=2.0
      --set sample.solid_fraction=0.3 --set stage.1.max_inertial_number=0.2 --set stage.2.max_steps=20000
      --set stage.3.axial_strain=0.01 --set output.thermo=2000 --set output.snapshot=0
      --set output.checkpoint=0 --threads 1)

# A log: no control codes, no progress line.
"${demo[@]}" --set output.directory='"log"' > run.log
grep -q "end of shear" run.log || { echo "the run did not finish"; cat run.log; exit 1; }
if grep -q $'\033' run.log || grep -q $'\r' run.log || grep -q "ETA" run.log; then
  echo "terminal control codes or a progress line in the log"; cat -A run.log | head; exit 1
fi

command -v script > /dev/null || { echo "cli_progress: no script(1), terminal part skipped"; exit 0; }
printf '%q ' "${demo[@]}" --set output.directory='"tty"' > cmd.sh
script -q -e -c "bash cmd.sh" tty.log > /dev/null
grep -q "end of shear" tty.log || { echo "the run under a terminal did not finish"; cat tty.log; exit 1; }
tr '\r' '\n' < tty.log > lines.log
# Stage 1 (isotropic servo) and 2 (equilibrate): no ETA from max_steps.
awk '/^stage 1\/3/,/^stage 3\/3/' lines.log > servo.log
grep -q "ETA unknown (ends at equilibrium" servo.log || { echo "servo stages: no 'ETA unknown'"; cat -A servo.log | head -30; exit 1; }
! grep -Eq "ETA [0-9]+ s" servo.log || { echo "servo stages: an ETA from max_steps"; grep -E "ETA [0-9]" servo.log | head; exit 1; }
# Stage 3 (triaxial): the ETA by axial strain.
awk '/^stage 3\/3/,0' lines.log > shear.log
grep -Eq "axial strain [0-9]+%  elapsed [0-9]+ s  ETA [0-9]+ s" shear.log \
  || { echo "triaxial stage: no ETA by axial strain"; cat -A shear.log | head -30; exit 1; }
echo "cli_progress: ok"
