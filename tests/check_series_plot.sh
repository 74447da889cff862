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
