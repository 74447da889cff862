#!/usr/bin/env bash
# The triaxial servo on several ranks: one sample prepared on 1 rank (stages 1-2, with a checkpoint
# at the end of stage 2), then the constant-p shear (stage 3) from it on 1 and on 2 ranks. Every
# servo input is a sum over all ranks, so the two shears agree to round-off amplified by the
# dynamics: measured ~1e-10 relative after 8800 steps; the bound 1e-7 (relative to each column's
# largest magnitude) still fails for any missing contact or unsummed rank (1e-3 or more).
set -euo pipefail
exe=$1; src=$2; mpiexec=$3
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cd "$work"
common=(--set sample.particles=400 --set sample.size_ratio=2.0 --set stage.1.max_inertial_number=0.2
        --set stage.2.max_steps=3000 --set stage.3.axial_strain=0.001 --set output.checkpoint=0
        --set output.snapshot=0 --set output.thermo=500 --set 'output.distribution_strains=[0.0,0.0005]' --threads 1)
"$mpiexec" -np 1 --allow-run-as-root "$exe" "$src/inputs/demo.toml" "${common[@]}" --set output.directory='"prep"' \
  --set output.stage_checkpoints=true > prep.log
ckpt=$(grep -o "end of stage 2: checkpoint [^ ]*" prep.log | awk '{print $NF}')
[ -f "$ckpt" ] || { echo "no prepared sample"; cat prep.log; exit 1; }
for np in 1 2; do
  "$mpiexec" -np $np --oversubscribe --allow-run-as-root "$exe" "$src/inputs/demo.toml" "${common[@]}" \
    --set output.directory="\"np$np\"" --restart "$ckpt" > np$np.log
done
grep -q "triaxial (constant_p)" np2.log || { cat np2.log; exit 1; }
/usr/bin/python3 - np1/thermo.csv np2/thermo.csv <<'PY'
import csv, sys
a = list(csv.DictReader(open(sys.argv[1]))); b = list(csv.DictReader(open(sys.argv[2])))
assert len(a) == len(b) and len(a) >= 10, (len(a), len(b))
assert float(a[-1]["eps_1"]) > 0.0009, a[-1]["eps_1"]
worst = 0.0
for k in ("p", "q", "eta", "eps_1", "eps_v", "solid_fraction", "contacts", "z_mech", "f_nr", "sigma_xx", "sigma_zz"):
    scale = max(abs(float(r[k])) for r in a + b)
    if scale == 0.0: continue
    worst = max(worst, max(abs(float(x[k]) - float(y[k])) / scale for x, y in zip(a, b)))
print(f"shear on 1 vs 2 ranks: largest difference {worst:.3g} of the column scale")
assert worst < 1e-7, worst
PY
# The distributions sum every rank's contacts and particles: the same histograms on 1 and 2 ranks.
/usr/bin/python3 - np1 np2 <<'PY'
import csv, sys
for name, exact in (("connectivity.csv", ("step", "contacts_per_particle", "particles")),
                    ("force_distribution.csv", ("step", "contacts", "bin_lo", "count"))):
    a = list(csv.DictReader(open(f"{sys.argv[1]}/{name}"))); b = list(csv.DictReader(open(f"{sys.argv[2]}/{name}")))
    assert len(a) == len(b) and len(a) > 0, (name, len(a), len(b))
    assert len({r["step"] for r in a}) == 2, name
    for x, y in zip(a, b):
        for k in exact: assert float(x[k]) == float(y[k]), (name, k, x, y)
    if name == "force_distribution.csv":
        assert all(abs(float(x["mean_normal_force"]) / float(y["mean_normal_force"]) - 1) < 1e-7 for x, y in zip(a, b))
print("distributions on 1 and 2 ranks: identical histograms")
PY
# Prepared on 2 ranks, its stage-end checkpoint restarted on 2 ranks: each rank gets its own lists
# back and the ghosts they index, and the triaxial stage reads the contacts (d-bar, the step-0 row)
# before its first step, so the ghosts must be there first (they were not: a double free). The
# shear continues bit for bit as in the uninterrupted 2-rank run.
"$mpiexec" -np 2 --oversubscribe --allow-run-as-root "$exe" "$src/inputs/demo.toml" "${common[@]}" \
  --set output.directory='"whole2"' --set output.stage_checkpoints=true --set output.checkpoint=2000 \
  --set output.keep_checkpoints=100 > whole2.log 2>&1 || { tail -20 whole2.log; exit 1; }
ckpt2=$(grep -o "end of stage 2: checkpoint [^ ]*" whole2.log | awk '{print $NF}' || true)
[ -f "$ckpt2" ] || { echo "no stage-2 checkpoint in whole2.log"; tail -20 whole2.log; exit 1; }
"$mpiexec" -np 2 --oversubscribe --allow-run-as-root "$exe" "$src/inputs/demo.toml" "${common[@]}" \
  --set output.directory='"resumed2"' --restart "$ckpt2" > resumed2.log 2>&1 || { tail -20 resumed2.log; exit 1; }
cmp -s <(tail -n +2 whole2/final.data) <(tail -n +2 resumed2/final.data) || { echo "the 2-rank shear from its stage-end checkpoint differs"; exit 1; }
# And from a periodic checkpoint in the middle of the shear: the servo's state (its integral
# terms and its automatic command interval) comes back with it, so the rest is bitwise too.
step2=${ckpt2##*_}; step2=$((10#${step2%.h5}))
mid=""
for f in whole2/checkpoint_*.h5; do s=${f##*_}; s=$((10#${s%.h5})); [ $s -gt $step2 ] && [ -z "$mid" ] && mid=$f; done
[ -n "$mid" ] || { echo "no checkpoint in the middle of stage 3"; ls whole2; exit 1; }
grep -q "a command every [0-9]* steps" whole2.log || { echo "no command interval reported"; exit 1; }
grep -q "a command every 10 steps" whole2.log && { echo "the automatic interval is the fixed one: the restart tests nothing"; exit 1; }
"$mpiexec" -np 2 --oversubscribe --allow-run-as-root "$exe" "$src/inputs/demo.toml" "${common[@]}" \
  --set output.directory='"mid2"' --restart "$mid" > mid2.log 2>&1 || { tail -20 mid2.log; exit 1; }
cmp -s <(tail -n +2 whole2/final.data) <(tail -n +2 mid2/final.data) || { echo "the shear from $mid differs"; exit 1; }
echo "shear from the mid-stage checkpoint $mid on 2 ranks: bitwise"
# I with d-bar: d-bar is measured on the stage's start once the lists exist. From the 1-rank
# checkpoint on 2 ranks the lists come back from the pair records, so they must be rebuilt before
# it is measured (it was measured on no lists: another rate on 2 ranks than on 1). And a stage
# resumed in the middle keeps the d-bar of its start (it was measured again on the sheared state).
for np in 1 2; do
  "$mpiexec" -np $np --oversubscribe --allow-run-as-root "$exe" "$src/inputs/demo.toml" "${common[@]}" \
    --set stage.3.diameter=dbar --set output.directory="\"dbar$np\"" --set output.checkpoint=1500 \
    --set output.keep_checkpoints=100 --restart "$ckpt" > dbar$np.log 2>&1 || { tail -20 dbar$np.log; exit 1; }
done
rate1=$(grep -o "I_dbar = .*" dbar1.log); rate2=$(grep -o "I_dbar = .*" dbar2.log)
[ -n "$rate1" ] && [ "$rate1" = "$rate2" ] || { echo "d-bar on 1 rank: '$rate1', on 2 ranks: '$rate2'"; exit 1; }
middle=$(ls dbar1/checkpoint_*.h5 | head -1)
"$mpiexec" -np 1 --allow-run-as-root "$exe" "$src/inputs/demo.toml" "${common[@]}" --set stage.3.diameter=dbar \
  --set output.directory='"dbar1mid"' --restart "$middle" > dbar1mid.log 2>&1 || { tail -20 dbar1mid.log; exit 1; }
cmp -s <(tail -n +2 dbar1/final.data) <(tail -n +2 dbar1mid/final.data) || { echo "the d-bar shear resumed from $middle differs"; exit 1; }
echo "I_dbar on 1 and 2 ranks from a 1-rank checkpoint: $rate1; resumed from $middle: bitwise"
echo "shear from a 2-rank stage-end checkpoint on 2 ranks: bitwise"
echo "cli_mpi_triaxial: OK"
