#!/usr/bin/env bash
# End to end on several ranks: the executable under mpirun gives the same thermo columns on 1 and
# 2 ranks (a cloud squeezed into a dense packing: 1000+ contacts; pair forces are the same bits on
# any rank count, only per-particle sum orders differ, so the columns agree to 1e-9 relative), and
# a bad [domain] request or a one-rank-only output fails on every rank with a message, not a hang.
set -euo pipefail
exe=$1; src=$2; mpiexec=$3
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cd "$work"
run() { local np=$1; shift; "$mpiexec" -np "$np" --oversubscribe --allow-run-as-root "$exe" "$src/tests/decks/quick.toml" \
  --set sample.solid_fraction=0.3 --set sample.particles=2000 --set 'stage.1.strain_rate=[-2.3e4,-2.3e4,-2.3e4]' \
  --set run.max_overlap=0.5 --set output.checkpoint=0 --threads 1 "$@"; }

run 1 --set output.directory='"np1"' > np1.log
run 2 --set output.directory='"np2"' > np2.log
grep -q "domain: 2 x 1 x 1 subdomains" np2.log || { echo "no decomposition reported"; cat np2.log; exit 1; }
/usr/bin/python3 - np1/thermo.csv np2/thermo.csv <<'PY'
import csv, sys
a = list(csv.DictReader(open(sys.argv[1]))); b = list(csv.DictReader(open(sys.argv[2])))
assert len(a) == len(b) and len(a) >= 3, (len(a), len(b))
assert float(a[-1]["contacts"]) > 1000, a[-1]["contacts"]
worst = 0.0
for ra, rb in zip(a, b):
    for k in ra:
        x, y = float(ra[k]), float(rb[k])
        scale = max(abs(x), abs(y))
        if scale > 1e-300: worst = max(worst, abs(x - y) / scale)
print(f"largest relative difference, 1 vs 2 ranks: {worst:.3g}")
assert worst < 1e-9, worst
PY

# A grid that does not multiply to the rank count: refused on every rank, nothing written.
if run 2 --set output.directory='"bad"' --set 'domain.grid=[3,1,1]' > bad.log 2>&1; then
  echo "a 3 x 1 x 1 grid on 2 ranks was accepted"; exit 1; fi
grep -q "\[domain\] grid = \[3, 1, 1\] needs 3 ranks but the run has 2" bad.log || { cat bad.log; exit 1; }
[ ! -e bad ] || { echo "output written before the error"; exit 1; }
# A one-rank-only output (a text dump) on 2 ranks: refused with status 2 and the key named,
# once, before anything is written.
set +e; run 2 --set output.directory='"dump2"' --set output.dump=100 > dump2.log 2>&1; rc=$?; set -e
[ $rc = 2 ] || { echo "a text dump on 2 ranks: status $rc, not 2"; cat dump2.log; exit 1; }
[ "$(grep -c "\[output\] dump = 100: text dumps are written by one-rank runs only" dump2.log)" = 1 ] ||
  { echo "a text dump on 2 ranks: not refused once by name"; cat dump2.log; exit 1; }
[ ! -e dump2 ] || { echo "output written before the dump refusal"; ls dump2; exit 1; }
echo "cli_mpi_ranks: OK"
