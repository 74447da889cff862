#!/usr/bin/env bash
# The executable on bad input: exit status 2, a message naming file, key and range, and the output
# directory left exactly as it was. Then --check, --version and a short good run.
set -euo pipefail
exe=$1; src=$2
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cd "$work"
mkdir -p out/demo && echo "precious" > out/demo/thermo.csv
before=$(ls -l --time-style=full-iso out/demo)

set +e
msg=$("$exe" "$src/inputs/demo.toml" --set material.poisson_ratio=0.7 2>&1); rc=$?
set -e
[ $rc = 2 ] || { echo "expected exit 2, got $rc: $msg"; exit 1; }
echo "$msg" | grep -q "poisson_ratio" || { echo "message lacks the key: $msg"; exit 1; }
echo "$msg" | grep -q "< 0.5" || { echo "message lacks the range: $msg"; exit 1; }
[ "$(ls -l --time-style=full-iso out/demo)" = "$before" ] || { echo "output directory was touched"; exit 1; }
[ "$(cat out/demo/thermo.csv)" = precious ] || { echo "thermo.csv overwritten"; exit 1; }

sed 's/shear_modulus/shear_moduls/' "$src/inputs/demo.toml" > typo.toml
set +e; msg=$("$exe" typo.toml 2>&1); rc=$?; set -e
[ $rc = 2 ] && echo "$msg" | grep -q "typo.toml:" && echo "$msg" | grep -q "did you mean 'shear_modulus'" \
  || { echo "typo not reported with file and suggestion: $msg"; exit 1; }

"$exe" "$src/inputs/demo.toml" --check --set output.directory='"fresh"' | grep -q "input is valid"
[ ! -e fresh ] || { echo "--check wrote its output directory"; exit 1; }
# --check runs the run's own checks: out/demo holds an earlier run's thermo.csv, which a fresh run refuses.
set +e; msg=$("$exe" "$src/inputs/demo.toml" --check 2>&1); rc=$?; set -e
[ $rc != 0 ] && echo "$msg" | grep -q -- "--overwrite" || { echo "--check passed a directory a run refuses: $msg"; exit 1; }
[ "$(cat out/demo/thermo.csv)" = precious ] || { echo "thermo.csv touched by --check"; exit 1; }
"$exe" --version | grep -q "polydem"
quick="$src/tests/decks/quick.toml"
"$exe" "$quick" --set stage.1.steps=20 --set sample.particles=200 --set output.directory='"o"' --threads 1 > run.log
grep -q "outputs in o" run.log
for f in o/initial.data o/final.data o/thermo.csv; do [ -s "$f" ] || { echo "missing $f"; exit 1; }; done
ls o | grep -q tmp && { echo "temporary file left behind"; exit 1; }
# Auto time step printed; a two-stage run switches friction; the per-particle dump has a header and
# step 0, rows in id order.
"$exe" "$quick" --set sample.particles=300 --set stage.1.steps=30 --set stage.2.steps=20 \
  --set output.dump=25 --set output.directory='"d"' --threads 1 > two.log
grep -q "timestep: auto, dt = 0.1 sqrt(m_min / K_max)" two.log || { echo "auto dt not printed"; exit 1; }
grep -q "friction = 0.3" two.log || { echo "stage friction not applied"; exit 1; }
head -1 d/dump_0.csv | grep -q "^id,position_x,position_y,position_z,velocity_x" || { echo "bad dump header"; exit 1; }
[ "$(wc -l < d/dump_0.csv)" = 301 ] && [ -s d/dump_25.csv ] && [ -s d/dump_50.csv ] || { echo "dumps missing"; exit 1; }
[ "$(cut -d, -f1 d/dump_25.csv | tail -n +2 | sort -n | tr '\n' ' ')" = "$(cut -d, -f1 d/dump_25.csv | tail -n +2 | tr '\n' ' ')" ] \
  || { echo "dump rows not in id order"; exit 1; }

# Safety stop: a time step far above the automatic one under fast compression blows overlaps up;
# the run stops (status 4, a safety stop) naming the particles and the step, after writing the state file.
set +e
msg=$("$exe" "$quick" --set sample.particles=300 --set stage.1.steps=4000 \
  --set 'stage.1.strain_rate=[-3e4,-3e4,-3e4]' --set run.timestep=2e-8 --set run.check_interval=10 \
  --set output.directory='"s"' --threads 1 2>&1); rc=$?
set -e
[ $rc = 4 ] || { echo "safety stop: expected exit 4, got $rc"; exit 1; }
echo "$msg" | grep -q "WARNING: \[run\] timestep" || { echo "no warning for a time step above auto"; exit 1; }
echo "$msg" | grep -Eq "step [0-9]+: overlap of particles id [0-9]+ and id [0-9]+" || { echo "safety message: $msg"; exit 1; }
grep -q "polydem state at safety stop" s/final.data || { echo "no state file at the stop"; exit 1; }
echo "cli_bad_input: ok"
