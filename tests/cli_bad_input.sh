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

"$exe" "$src/inputs/demo.toml" --check | grep -q "input is valid"
"$exe" --version | grep -q "polydem"
"$exe" "$src/inputs/demo.toml" --set stage.1.steps=20 --set sample.particles=200 --set output.directory='"o"' --threads 1 > run.log
grep -q "outputs in o" run.log
for f in o/initial.data o/final.data o/thermo.csv; do [ -s "$f" ] || { echo "missing $f"; exit 1; }; done
ls o | grep -q tmp && { echo "temporary file left behind"; exit 1; }
echo "cli_bad_input: ok"
