#!/usr/bin/env bash
# scripts/coordination.py (issue 20's rattler rules) against two independent answers:
#  1. a hand-built packing whose contacts are known: a periodic 4x4x4 simple cubic lattice of
#     touching spheres (spacing 1, radius 0.5 + 5e-10) with one site empty; in the vacancy, sphere
#     E1 (radius 0.3, 0.25 off the centre along +x) touches the +x site only, and sphere E2
#     (radius 0.21, 0.25 off along -x) touches E1 only. N = 65, C = 186 + 2 = 188. One pass
#     (Thornton) takes out E2: Z_mech = 375/64. The iterative rule then takes out E1 too (left with
#     1 contact): 63 lattice spheres, 186 contacts, 372/63; so does the <4 rule (all have 5 or 6).
#  2. a packing prepared by polydem: Z and Z_mech recounted from the checkpoint's positions and
#     radii are those polydem printed at the end of the stage (its own contact counts).
set -euo pipefail
exe=$1; src=$2; py=${3:-/usr/bin/python3}
"$py" -c "import numpy, scipy, h5py" 2>/dev/null || { echo "python3-numpy, -scipy or -h5py missing: skipped"; exit 77; }
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cd "$work"
"$py" - "$src/scripts/coordination.py" <<'PY'
import importlib.util, sys
import h5py, numpy as np
spec = importlib.util.spec_from_file_location("coordination", sys.argv[1])
c = importlib.util.module_from_spec(spec); spec.loader.exec_module(c)
g = np.arange(4) + 0.5
sites = [np.array([i, j, k]) for i in g for j in g for k in g]
vacancy = sites.pop(21)
x = np.array(sites + [vacancy + [0.25, 0, 0], vacancy - [0.25, 0, 0]]) - 7.0   # positions outside [lo, lo+L) wrap
r = np.array([0.5 + 5e-10] * 63 + [0.3, 0.21])
with h5py.File("lattice.h5", "w") as f:
    f.attrs["box_lo"] = [-7.0, -7.0, -7.0]; f.attrs["box_length"] = [4.0, 4.0, 4.0]
    f["particles/position"] = x; f["particles/radius"] = r
m = c.measures("lattice.h5")
want = {"N": 65, "C": 188, "Z": 376 / 65, "Z_mech": 375 / 64, "Z_mech_iter2": 372 / 63, "Z_mech_iter4": 372 / 63,
        "f_NR": 63 / 65, "f_iter2": 63 / 65, "f_iter4": 63 / 65}
for k, v in want.items():
    assert abs(m[k] - v) < 1e-12, (k, m[k], v)
print("lattice with a vacancy and a two-sphere chain: every count as constructed")
# scripts/force_network.py on the same packing: the Hertz forces sqrt(R*) delta^1.5 of the
# constructed overlaps (186 lattice contacts of 1e-9, E1 on the +x site 0.05 + 5e-10, E2 on E1 0.01).
spec = importlib.util.spec_from_file_location("force_network", sys.argv[1].replace("coordination.py", "force_network.py"))
fn = importlib.util.module_from_spec(spec); spec.loader.exec_module(fn)
hertz = lambda a, b, d: np.sqrt(a * b / (a + b)) * d ** 1.5
rl = 0.5 + 5e-10
f = np.array([hertz(rl, rl, 1e-9)] * 186 + [hertz(0.3, rl, 0.3 + rl - 0.75), hertz(0.3, 0.21, 0.01)])
x = f / f.mean()
got = fn.measures("lattice.h5")
want = {"C": 188, "cv": x.std(), "strong": 2 / 188, "strong_share": x[x > 1].sum() / x.sum(), "max": x.max()}
for k, v in want.items():
    assert abs(got[k] - v) <= 1e-9 * max(1.0, abs(v)), (k, got[k], v)
print("force_network: the constructed forces' spread and strong network")
PY
"$exe" "$src/inputs/demo.toml" --set sample.particles=400 --set stage.1.max_inertial_number=0.2 \
  --set stage.2.max_steps=3000 --set stage.3.max_steps=1 --set output.checkpoint=0 --set output.snapshot=0 \
  --set output.thermo=1000 --set output.stage_checkpoints=true --set output.directory='"prep"' --threads 1 > prep.log
line=$(grep "at equilibrium" prep.log | head -1)
ckpt=$(grep -o "end of stage 1: checkpoint [^ ]*" prep.log | awk '{print $NF}')
[ -n "$line" ] && [ -f "$ckpt" ] || { echo "no stage-1 equilibrium or checkpoint"; cat prep.log; exit 1; }
"$py" - "$src/scripts/coordination.py" "$ckpt" "$line" <<'PY'
import importlib.util, re, sys
spec = importlib.util.spec_from_file_location("coordination", sys.argv[1])
c = importlib.util.module_from_spec(spec); spec.loader.exec_module(c)
m = c.measures(sys.argv[2])
z = float(re.search(r"Z = ([0-9.]+)", sys.argv[3]).group(1)); zm = float(re.search(r"Z_mech = ([0-9.]+)", sys.argv[3]).group(1))
print(f"polydem: Z = {z}, Z_mech = {zm}; recounted: Z = {m['Z']:.4f}, Z_mech = {m['Z_mech']:.4f}, iter2 {m['Z_mech_iter2']:.4f}")
assert abs(m["Z"] - z) < 6e-4 and abs(m["Z_mech"] - zm) < 6e-4, (m, z, zm)
assert m["Z_mech_iter2"] > 0 and m["f_iter2"] <= 1.0
PY
echo "check_coordination: OK"
