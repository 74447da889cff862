#!/usr/bin/env bash
# Step 0 of a run from a loaded packing: its thermo row, its text dump and its snapshot come
# after the set-up force pass, so they carry the packing's forces, p and unbalanced force (they
# were written before it, with every force 0). A packing squeezed by the quick deck's first stage
# is read back as [sample] file; the step-0 row's p must be positive and within 20 % of the next
# row's (the same contacts one step later), and the step-0 dump's forces those of step 1 within
# 20 % in their sum of magnitudes.
set -euo pipefail
exe=$1; src=$2
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cd "$work"
"$exe" "$src/tests/decks/quick.toml" --set sample.solid_fraction=0.3 --set sample.particles=600 \
  --set 'stage.1.strain_rate=[-2.3e4,-2.3e4,-2.3e4]' --set run.max_overlap=0.5 --set stage.2.steps=1 \
  --set output.directory='"squeeze"' --threads 1 > squeeze.log
cat > loaded.toml <<TOML
[run]
timestep = "auto"
max_overlap = 0.5
[material]
shear_modulus = 29e9
poisson_ratio = 0.2
density = 2650.0
friction = 0.15
restitution = 0.5
[sample]
file = "squeeze/final.data"
[neighbor]
method = "multi"
skin = 0.2
[[stage]]
type = "run"
steps = 2
[output]
directory = "loaded"
thermo = 1
dump = 1
TOML
"$exe" loaded.toml --threads 1 > loaded.log
/usr/bin/python3 - loaded/thermo.csv loaded/dump_0.csv loaded/dump_1.csv <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
r0, r1 = rows[0], rows[1]
assert int(r0["step"]) == 0 and int(r1["step"]) == 1, (r0["step"], r1["step"])
p0, p1 = float(r0["p"]), float(r1["p"])
assert p0 > 0 and abs(p0 - p1) < 0.2 * p1, ("step-0 p", p0, "step-1 p", p1)
assert float(r0["unbalanced_force"]) > 0, r0["unbalanced_force"]
def force_sum(path):
    d = list(csv.DictReader(open(path)))
    keys = [k for k in d[0] if k.startswith("f")]
    assert keys, list(d[0])
    return sum(abs(float(r[k])) for r in d for k in keys)
f0, f1 = force_sum(sys.argv[2]), force_sum(sys.argv[3])
assert f0 > 0 and abs(f0 - f1) < 0.2 * f1, ("step-0 forces", f0, "step-1", f1)
print(f"step 0: p = {p0:.6g} Pa (step 1: {p1:.6g}), sum |f| = {f0:.6g} N (step 1: {f1:.6g})")
PY
echo "cli_step_zero: OK"
