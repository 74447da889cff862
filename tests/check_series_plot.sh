#!/usr/bin/env bash
# scripts/plot.py --series (the paper's Figures 9-11, 14, 15: end-of-shear values against the
# inertial number) on synthetic runs: two samples x three I_dmax made by tests/series_runs.py with
# the thermo.csv columns of tests/fixtures/thermo_header.csv. Checks that the five PNGs are printed
# and written, that series.csv holds the known values normalised by the right run (the one at
# I_dmax = 1e-3 by default; the smallest I with --reference smallest), and that the single-run usage
# still works. With POLYDEM, first checks that a real run still writes the fixture's header.
# Usage: check_series_plot.sh SOURCE_DIR WORK_DIR PYTHON [POLYDEM].
# Exit 77 (CTest: skipped) when matplotlib is missing.
set -euo pipefail
source_dir=$1 work=$2 python=$3 polydem=${4:-}
"$python" -c "import matplotlib, numpy" 2>/dev/null || { echo "check_series_plot.sh: python3-matplotlib missing"; exit 77; }
header=$source_dir/tests/fixtures/thermo_header.csv
plot=$source_dir/scripts/plot.py
runs=$source_dir/tests/series_runs.py
rm -rf "$work"
mkdir -p "$work"

if [ -n "$polydem" ]; then
  "$polydem" "$source_dir/tests/decks/quick.toml" --set output.directory="\"$work/real\"" \
    --set stage.1.steps=20 --set stage.2.steps=10 --set output.thermo=10 >"$work/real.log" 2>&1 \
    || { cat "$work/real.log"; exit 1; }
  if ! diff <(head -n 1 "$work/real/thermo.csv") "$header" >"$work/header.diff"; then
    cat "$work/header.diff"
    echo "check_series_plot.sh: FAIL: thermo.csv columns changed: update $header" \
         "(head -n 1 of a new thermo.csv) and check scripts/plot.py's column names"
    exit 1
  fi
  echo "check_series_plot.sh: a real run writes the header of $header"
fi

"$python" "$runs" make "$header" "$work/runs"

check_pngs() {  # LOG EXPECTED_COUNT
  local pngs
  pngs=$(grep '\.png$' "$1" || true)
  [ "$(echo "$pngs" | grep -c .)" -eq "$2" ] || { echo "check_series_plot.sh: FAIL: expected $2 PNGs in $1"; exit 1; }
  for png in $pngs; do
    [ -s "$png" ] || { echo "check_series_plot.sh: FAIL: $png is missing or empty"; exit 1; }
    head -c 8 "$png" | od -An -c | grep -q 'P   N   G' || { echo "check_series_plot.sh: FAIL: $png is not a PNG"; exit 1; }
  done
}

r=$work/runs
"$python" "$plot" --series "$r"/A5/I_1e-02 "$r"/A5/I_1e-03 "$r"/A5/I_1e-04 \
                  --series "$r"/B20/I_1e-04 "$r"/B20/I_1e-02 "$r"/B20/I_1e-03 \
                  --out "$work/plots" | tee "$work/plot.log"
check_pngs "$work/plot.log" 5
for name in fig9_eta_vs_I fig10_phi_vs_I fig11_z_mech_vs_I fig14_f_nr_vs_I fig15_eta_vs_I_d50_dbar; do
  grep -q "/$name.png\$" "$work/plot.log" || { echo "check_series_plot.sh: FAIL: no $name.png"; exit 1; }
done
"$python" "$runs" verify "$r" "$work/plots/series.csv" 1e-3
# The markdown table of the same series.csv: one row per run, eta with its error bar.
table=$("$python" "$(dirname "$plot")/series_table.py" "$work/plots/series.csv")
[ "$(echo "$table" | grep -c '^| \(A5\|B20\) |')" = 6 ] || { echo "$table"; echo "check_series_plot.sh: FAIL: table rows"; exit 1; }
echo "$table" | grep -q '| 0.600 ± 0.0005 | 1.000 ± 0.0008 |' || { echo "$table"; echo "check_series_plot.sh: FAIL: table values"; exit 1; }
# Seeds: groups labelled "X seed K" are drawn as one curve through their mean, bars 1 sd over the
# seeds, tabled in series_seeds.csv. The two synthetic samples as two "seeds" of X: by the model
# of series_runs.py (eta = 0.60 + slope log10(I / 1e-3), slopes 0.02 and 0.05), at I = 1e-2 the
# mean is 0.635 and the sd 0.03 / sqrt(2) = 0.0212; normalised, (1.0333 + 1.0833) / 2 = 1.0583.
"$python" "$plot" --series "$r"/A5/I_1e-0{2,3,4} --label "X seed 1" --series "$r"/B20/I_1e-0{2,3,4} --label "X seed 2" \
                  --out "$work/plots_seeds" | tee "$work/plot_seeds.log"
check_pngs "$work/plot_seeds.log" 5
grep -q "series 'X': 2 seeds drawn as their mean" "$work/plot_seeds.log" || { echo "check_series_plot.sh: FAIL: no seed message"; exit 1; }
"$python" - "$work/plots_seeds/series_seeds.csv" <<'PY' || { echo "check_series_plot.sh: FAIL: series_seeds.csv"; exit 1; }
import csv, sys
rows = {round(float(r["i_dmax"]), 6): r for r in csv.DictReader(open(sys.argv[1]))}
assert sorted(rows) == [0.0001, 0.001, 0.01], rows.keys()
r = rows[0.01]
assert r["series"] == "X (2 seeds)" and r["seeds"] == "2", r
for key, want, tol in (("eta_mean", 0.635, 1e-3), ("eta_sd", 0.0212, 1e-3), ("eta_normalised_mean", 1.0583, 2e-3),
                       ("phi_mean", 0.66 - 0.005 * 1.75, 1e-3)):
    assert abs(float(r[key]) - want) < tol, (key, r[key], want)
assert abs(float(rows[0.001]["eta_sd"])) < 1e-3, rows[0.001]["eta_sd"]
print("series_seeds.csv: the seeds' mean and sd of the model")
PY

# --seeds: three seeds of one sample at two I, written by hand; mean and sd (n - 1) by hand:
# eta 0.70, 0.72, 0.74 -> 0.720 +- 0.02; f_NR 0.50, 0.52, 0.51 -> 0.510 +- 0.01.
{
  echo "series,run,reference,eps_1,i_dmax,i_d50,i_dbar,eta,eta_normalised,phi,phi_normalised,z_mech,z_mech_normalised,f_nr,f_nr_normalised"
  echo "S seed 1,a,1,0.02,0.001,0.0005,0.0006,0.70,1,0.66,1,4.7,1,0.50,1"
  echo "S seed 2,b,1,0.02,0.00100004,0.0005,0.0006,0.72,1,0.66,1,4.7,1,0.52,1"
  echo "S seed 3,c,1,0.02,0.000999,0.0005,0.0006,0.74,1,0.66,1,4.7,1,0.51,1"
  echo "S seed 1,d,0,0.02,0.005,0.0025,0.003,0.77,1.1,0.66,0.999,4.6,0.98,0.48,0.96"
  echo "S seed 2,e,0,0.02,0.005,0.0025,0.003,0.77,1.07,0.66,0.999,4.6,0.98,0.48,0.92"
  echo "T,f,1,0.02,0.001,0.0005,0.0006,0.9,1,0.7,1,4.5,1,0.4,1"
} > "$work/seeds.csv"
seeds=$("$python" "$(dirname "$plot")/series_table.py" --seeds "$work/seeds.csv")
echo "$seeds"
echo "$seeds" | grep -q '^| S | 1e-03 | 3 | 0.720 ± 0.02 | 1.000 ± 0 | 1.0000 ± 0 | 1.000 ± 0 | 0.510 ± 0.01 |$' \
  || { echo "check_series_plot.sh: FAIL: --seeds row at 1e-3"; exit 1; }
echo "$seeds" | grep -q '^| S | 5e-03 | 2 | 0.770 ± 0 | 1.085 ± 0.02 |' || { echo "check_series_plot.sh: FAIL: --seeds row at 5e-3"; exit 1; }
[ "$(echo "$seeds" | grep -c '^| T ')" = 0 ] || { echo "check_series_plot.sh: FAIL: a series with no seed grouped"; exit 1; }

"$python" "$plot" --series "$r"/A5/I_1e-0{2,3,4} --series "$r"/B20/I_1e-0{2,3,4} --reference smallest \
                  --window 0 --strain 0.01 --out "$work/plots_smallest" | tee "$work/plot_smallest.log"
check_pngs "$work/plot_smallest.log" 5
"$python" "$runs" verify "$r" "$work/plots_smallest/series.csv" 1e-4 point

# A run that did not reach --strain is left out with a message, not plotted at the wrong strain.
if "$python" "$plot" --series "$r"/A5/I_1e-0{2,3,4} --strain 0.03 --out "$work/plots_short" >"$work/short.log" 2>&1; then
  cat "$work/short.log"; echo "check_series_plot.sh: FAIL: --strain beyond the runs' shear succeeded"; exit 1
fi
grep -q 'short of --strain' "$work/short.log" || { cat "$work/short.log"; echo "check_series_plot.sh: FAIL: no message"; exit 1; }

# The single-run usage is unchanged: Figures 6-8 of one of the runs.
"$python" "$plot" "$r/A5/I_1e-03" | tee "$work/single.log"
check_pngs "$work/single.log" 4
echo "check_series_plot.sh: OK"
