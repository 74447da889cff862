#!/usr/bin/env bash
# The checks of a run's start run before its first write, and --check runs the same ones (a deck
# that --check passes does not fail at start-up): a particle too large for the box, subdomains
# thinner than the ghost halo (3 ranks), an unstable time step, initial overlaps above
# [run] max_overlap; each is refused with the output directory never created. Then the warnings of
# the sample: a size ratio the particle count cannot realise, a [material] density that disagrees
# with a sample file's masses, and density optional with a sample file.
set -euo pipefail
exe=$1; src=$2; mpiexec=${3:-}
work=$(mktemp -d); [ -n "${KEEP:-}" ] || trap 'rm -rf "$work"' EXIT; echo "work: $work"
cd "$work"
quick="$src/tests/decks/quick.toml"
fail() { echo "FAIL: $*"; exit 1; }
# refused PATTERN ARGS...: the run and its --check both fail naming PATTERN, with exit status
# $status (default 2; README, Exit status); no output directory "o".
refused() {
  local pattern=$1; shift
  local msg rc mode
  for mode in run check; do
    local extra=(); [ $mode = check ] && extra=(--check)
    set +e; msg=$("$@" --set output.directory='"o"' "${extra[@]}" 2>&1); rc=$?; set -e
    [ $rc != 0 ] || fail "$mode accepted (exit 0): $*"$'\n'"$msg"
    [ $rc = "${status:-2}" ] || fail "$mode: exit status $rc, not ${status:-2} (README, Exit status): $*"$'\n'"$msg"
    echo "$msg" | grep -q -- "$pattern" || fail "$mode: message lacks '$pattern': $msg"
    [ ! -e o ] || fail "$mode: the output directory was created: $*"
    echo "$mode refused as expected: $(echo "$msg" | grep -- "$pattern" | head -1)"
  done
}
small=(--set sample.particles=200 --set stage.1.steps=20 --set stage.2.steps=10 --threads 1)

# An output directory that cannot be made (under a regular file; a name above NAME_MAX): refused
# by the run and by --check alike, before anything is written.
touch afile
for dir in afile/sub "$(printf 'n%.0s' $(seq 1 300))"; do
  for mode in run check; do
    extra=(); [ $mode = check ] && extra=(--check)
    set +e; msg=$("$exe" "$quick" "${small[@]}" --set output.directory="\"$dir\"" "${extra[@]}" 2>&1); rc=$?; set -e
    [ $rc = 2 ] || fail "$mode with output.directory = ${dir:0:20}...: expected exit 2, got $rc: $msg"
    echo "$msg" | grep -qE "Not a directory|File name too long" || fail "$mode: no OS reason: $msg"
  done
done
[ -f afile ] && [ ! -e "afile/sub" ] || fail "afile changed"

# --- Item 7: one particle, in a box smaller than twice its diameter (generation refuses it) ------
status=3 refused "sample" "$exe" "$quick" "${small[@]}" --set sample.particles=1
# The box side is over twice the largest diameter (generation places them) but under twice the
# largest cut-off d_max + skin (the first neighbor build would refuse it).
refused "cut-off" "$exe" "$quick" "${small[@]}" --set sample.particles=20 --set sample.psd=mono \
  --set sample.size_ratio=1.0 --set neighbor.skin=1.0
# Subdomains thinner than the ghost halo: 200 particles (box 2.73 mm, cut-off 0.95 mm) over 3
# ranks along x (0.91 mm each).
if [ -n "$mpiexec" ]; then
  refused "thinner than the largest ghost halo" "$mpiexec" -np 3 --oversubscribe --allow-run-as-root "$exe" "$quick" \
    "${small[@]}" --set 'domain.grid=[3,1,1]'
fi

# --- Item 11: an unstable time step is named, with its limit, before any output -------------------
refused "stable limit" "$exe" "$quick" "${small[@]}" --set run.timestep=1e-6
refused "\[run\] timestep" "$exe" "$quick" "${small[@]}" --set run.timestep=1e-6

# Mid-run: a box compressed below twice the cut-off at a time step 4 times the automatic one,
# with the safety check off: the neighbor build's error names the time step and its limit, and the
# state is kept in final.data as at a safety stop.
set +e
msg=$("$exe" "$quick" --set sample.particles=300 --set stage.1.steps=4000 --set 'stage.1.strain_rate=[-3e4,-3e4,-3e4]' \
  --set run.timestep=2e-8 --set run.check_interval=1000000 --set output.directory='"blown"' --threads 1 2>&1); rc=$?
set -e
[ $rc != 0 ] || fail "the blown-up run exited 0"
echo "$msg" | grep -q "time step 2e-08 s: the stable limit is [0-9.e-]* s, the automatic value" \
  || fail "the mid-run error does not name the time step and its limit: $msg"
grep -q "polydem state at safety stop" blown/final.data || fail "no state kept at the mid-run error"
echo "mid-run error as expected: $(echo "$msg" | grep "time step 2e-08" | head -1)"

# --- Item 20: initial overlaps against [run] max_overlap ------------------------------------------
"$exe" "$quick" "${small[@]}" --set output.directory='"src"' > src.log
# Particle 2 moved to touch particle 1 with an overlap of half the smaller radius.
/usr/bin/python3 - src/initial.data overlap.data <<'PY'
import sys
lines = open(sys.argv[1]).read().splitlines()
start = lines.index("Atoms # sphere") + 2
rows = {}
for k in range(start, len(lines)):
    w = lines[k].split()
    if w and not w[0].isdigit(): break  # the next section (Velocities)
    if w: rows[int(w[0])] = k
w1, w2 = lines[rows[1]].split(), lines[rows[2]].split()
r1, r2 = float(w1[2]) / 2, float(w2[2]) / 2
w2[4:7] = [repr(float(w1[4]) + r1 + r2 - 0.5 * min(r1, r2)), w1[5], w1[6]]
lines[rows[2]] = " ".join(w2)
open(sys.argv[2], "w").write("\n".join(lines) + "\n")
PY
cat > from_file.toml <<EOF
[material]
shear_modulus = 29e9
poisson_ratio = 0.2
density = 2650.0
[sample]
file = "overlap.data"
[[stage]]
type = "run"
steps = 20
EOF
refused "particles id [0-9]* and id [0-9]* overlap by" "$exe" from_file.toml --threads 1
refused "max_overlap" "$exe" from_file.toml --threads 1
# Allowed when max_overlap is raised above it.
"$exe" from_file.toml --threads 1 --set run.max_overlap=1.0 --set output.directory='"ok"' --check > ok.log \
  || { cat ok.log; fail "an overlap under max_overlap refused"; }

# --- Item 10: [material] density with a sample file ---------------------------------------------
sed -e 's/overlap.data/src\/initial.data/' -e '/^density/d' from_file.toml > no_density.toml
"$exe" no_density.toml --threads 1 --set output.directory='"nd"' > nd.log 2>&1 || { cat nd.log; fail "density required with a sample file"; }
grep -q "density 2650 kg/m^3, from the masses" nd.log || { cat nd.log; fail "the file's density not reported"; }
sed -e 's/overlap.data/src\/initial.data/' -e 's/^density = .*/density = 1000.0/' from_file.toml > other_density.toml
"$exe" other_density.toml --threads 1 --check > od.log 2>&1 || { cat od.log; fail "--check of other_density.toml"; }
grep -q "WARNING: \[material\] density = 1000 kg/m^3 disagrees with the masses" od.log || { cat od.log; fail "no density warning"; }
"$exe" "${quick}" "${small[@]}" --check > same_density.log
! grep -q "disagrees" same_density.log || fail "a density warning for a generated sample"

# --- Item 8: a size ratio the particle count cannot realise ---------------------------------------
"$exe" "$quick" --set sample.particles=3000 --set sample.size_ratio=100 --set sample.solid_fraction=0.1 \
  --set output.directory='"wide"' --check > wide.log
line=$(grep "WARNING: \[sample\] size ratio 100 requested" wide.log) || { cat wide.log; fail "no size-ratio warning"; }
realised=$(echo "$line" | sed -n 's/.*d_max\/d_min = \([0-9.e+]*\) realised.*/\1/p')
needed=$(echo "$line" | sed -n 's/.*from about \([0-9]*\) particles.*/\1/p')
/usr/bin/python3 -c "import sys; r, n = float('$realised'), int('$needed'); sys.exit(0 if r < 90 and n > 3000 else 1)" \
  || fail "warning numbers: realised $realised, needed $needed"
[ "$(grep -c "size ratio" wide.log)" = 1 ] || fail "more than one size-ratio line"
"$exe" "$quick" "${small[@]}" --check > narrow.log
! grep -q "size ratio" narrow.log || fail "a size-ratio warning for a reachable ratio"
echo "cli_preflight: ok"
